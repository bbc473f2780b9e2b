"""The Python API's arguments checked for their kind before they are used.

``master.simulate``, ``master.Session`` and ``auvtrack.simulate`` take lists of names, paths
and mappings; the command line always passes the right kinds, a script may not. Without
these checks a string where a list belongs was read letter by letter (``record="Vehicle.*"``
recorded the glob ``'V'``: "matches no variable"), and a wrong kind failed deep inside
(``'list' object has no attribute 'items'``, ``expected str, bytes or os.PathLike object``)
without naming the argument. Each function returns the value in the kind the caller uses,
or raises ``MasterError`` naming the argument, what it needs and what it got.
"""
from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from master.errors import MasterError


def _got(value) -> str:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


def names(value, argument: str) -> list[str]:
    """A list of strings: None -> [], one string -> [that string] (not its letters), any
    other iterable of strings -> a list of them."""
    if value is None:
        return []
    if isinstance(value, str):
        return [value]
    if isinstance(value, (bytes, Mapping)) or not _iterable(value):
        raise MasterError(f"{argument} must be a list of strings (got {_got(value)})")
    items = list(value)
    for item in items:
        if not isinstance(item, str):
            raise MasterError(f"{argument} must be a list of strings (got {_got(item)} in it)")
    return items


def path(value, argument: str, optional: bool = False) -> Path | None:
    """A path (str or os.PathLike); None only when ``optional``."""
    if value is None and optional:
        return None
    if isinstance(value, str) and value:
        return Path(value)
    if isinstance(value, os.PathLike) and not isinstance(value, bytes):
        fs = os.fspath(value)
        if isinstance(fs, str) and fs:
            return Path(fs)
    need = "a path (str or os.PathLike)" + (" or None" if optional else "")
    raise MasterError(f"{argument} must be {need} (got {_got(value)})")


def mapping(value, argument: str, keys: str = "\"Component.variable\"") -> dict:
    """A dict with string keys; None -> {}."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise MasterError(f"{argument} must be a dict of {keys} -> value (got {_got(value)})")
    for key in value:
        if not isinstance(key, str):
            raise MasterError(f"{argument} must be a dict of {keys} -> value (got the key "
                              f"{_got(key)})")
    return dict(value)


def _iterable(value) -> bool:
    try:
        iter(value)
    except TypeError:
        return False
    return True
