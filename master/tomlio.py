"""Reading a TOML file (events, campaigns) with every failure as one ``MasterError``."""

from __future__ import annotations

import sys
from pathlib import Path

from master.errors import MasterError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def read_toml(path: Path, display: str) -> dict:
    """The document of ``path``; MasterError (``display: not valid TOML: ...``) for text
    that is not UTF-8 or not TOML, also for values nested too deeply for the parser, and
    ``display: cannot read: ...`` for a file that cannot be read."""
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise MasterError(f"{display}: not valid TOML: {e}") from None
    except OSError as e:  # unreadable (permissions), a folder
        raise MasterError(f"{display}: cannot read: {e.strerror or e}") from None
    except RecursionError:
        raise MasterError(f"{display}: not valid TOML: arrays or tables nested too deeply") from None
