"""No per-user cache folder to be found (no HOME, no XDG_CACHE_HOME, and a user id the
password database does not know: `docker run --user 1234`, CI containers): one line that
says what to set, no traceback (was platformdirs' RuntimeError traceback, or with an older
platformdirs a relative '~/.cache' made in the working folder); the C loops fall back to
Python (master.native)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from master import MasterError, extracted, native, usercache
from master.run import native_exchange

# the CLI in a process whose user id has no entry in the password database
NO_PASSWD_ENTRY = ("import pwd, sys\n"
                   "def unknown(uid): raise KeyError(f'getpwuid(): uid not found: {uid}')\n"
                   "pwd.getpwuid = unknown\n"
                   "from auvtrack.cli import entry\n"
                   "sys.argv[0] = 'auvtrack'\n"
                   "entry()\n")


@pytest.mark.parametrize("args", [("build",), ("run", "--stop-time", "1", "--no-progress")])
def test_a_command_is_one_line_saying_what_to_set(tmp_path, args):
    proc = subprocess.run([sys.executable, "-c", NO_PASSWD_ENTRY, *args], capture_output=True,
                          text=True, cwd=tmp_path,
                          env={k: v for k, v in os.environ.items()
                               if k not in ("HOME", "XDG_CACHE_HOME", "AUVTRACK_FMU_CACHE")})
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith("auvtrack: error: cannot tell where the per-user cache")
    assert "XDG_CACHE_HOME" in lines[0] and "HOME" in lines[0]
    assert not any(tmp_path.iterdir())    # nothing made in the working folder ('~/.cache')


@pytest.fixture
def no_home(monkeypatch):
    import pwd
    for name in ("HOME", "XDG_CACHE_HOME", extracted.ENVIRONMENT):
        monkeypatch.delenv(name, raising=False)

    def unknown(uid):
        raise KeyError(uid)
    monkeypatch.setattr(pwd, "getpwuid", unknown)


def test_the_caches_say_so_and_the_c_loops_fall_back(no_home):
    with pytest.raises(MasterError, match="set XDG_CACHE_HOME or HOME"):
        usercache.folder()
    with pytest.raises(MasterError):
        extracted.cache_root()
    assert native.library(native_exchange.SOURCE) is None


def test_an_xdg_cache_home_is_enough(no_home, monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert usercache.folder() == tmp_path / "auvtrack"
    assert extracted.cache_root() == tmp_path / "auvtrack" / "fmus-extracted"
    assert native.cache_folder() == Path(tmp_path / "auvtrack" / "native")
