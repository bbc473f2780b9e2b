"""What the workers of one test run share (pytest-xdist runs each worker as a session of
its own): a folder (``shared_folder``) and a build made in it by one of them (``once``)."""
from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path


def shared_folder(tmp_path_factory, name: str) -> Path:
    """``name`` in the folder every worker of this test run shares (the base temporary
    folder, or its parent under pytest-xdist, which gives each worker one below it)."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    return base / name


def once(folder: Path, make) -> dict:
    """``make(folder)`` (a JSON-able result) run by one process of the test run, the others
    waiting for it and reading its result (``folder/.made``, written last)."""
    folder.mkdir(parents=True, exist_ok=True)
    done = folder / ".made"
    with open(folder.with_name(folder.name + ".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.is_file():
            done.write_text(json.dumps(make(folder)))
        return json.loads(done.read_text())
