"""The C binaries the FMUs carry are compiled once per machine (fmus.build's binary cache,
``auvtrack build`` keeps them in ``<cache_root>/binaries``), and a wheel's prebuilt ones
are taken as they are."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fmus import build


def counting(made: list):
    def compile_into(folder: Path):
        made.append(folder)
        (folder / "lib.so").write_text("binary")
        return (folder / "lib.so",)
    return compile_into


def test_compiled_once_into_the_cache_then_taken_from_it(tmp_path):
    made = []
    first = build._prebuilt_or_compiled("none.digest", "d1", ("lib.so",), counting(made),
                                        tmp_path / "cache")
    again = build._prebuilt_or_compiled("none.digest", "d1", ("lib.so",), counting(made),
                                        tmp_path / "cache")
    assert len(made) == 1 and first == again and first[0].read_text() == "binary"
    assert first[0].parent.parent == tmp_path / "cache"
    other = build._prebuilt_or_compiled("none.digest", "d2", ("lib.so",), counting(made),
                                        tmp_path / "cache")
    assert len(made) == 2 and other != first          # other sources: compiled again


def test_without_a_cache_each_call_compiles_into_a_folder_of_its_own(tmp_path):
    made = []
    a = build._prebuilt_or_compiled("none.digest", "d1", ("lib.so",), counting(made))
    b = build._prebuilt_or_compiled("none.digest", "d1", ("lib.so",), counting(made))
    assert len(made) == 2 and a != b


def test_a_failed_or_interrupted_compile_leaves_nothing_in_the_cache(tmp_path):
    def fails(folder):
        (folder / "lib.so").write_text("half")
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        build._prebuilt_or_compiled("none.digest", "d1", ("lib.so",), fails, tmp_path / "cache")
    assert [p.suffix for p in (tmp_path / "cache").iterdir()] == [".lock"]   # an empty file


def test_the_key_names_the_compiler(tmp_path, monkeypatch):
    key = build._compiler_key("d1")
    other_cc = tmp_path / "cc"
    other_cc.write_text("#!/bin/sh\n")
    other_cc.chmod(0o755)
    monkeypatch.setenv("CC", str(other_cc))
    assert build._compiler_key("d1") != key


# a build's process that compiles into the cache: it writes half a binary, says so on
# stdout, then waits (to be killed there, or to finish after WAIT_S)
CHILD = """
import sys, time
from pathlib import Path
from fmus import build
def compile_into(folder):
    (folder / "lib.so").write_text("half")
    print("compiling", flush=True)
    time.sleep(float(sys.argv[2]))
    (folder / "lib.so").write_text("binary")
    return (folder / "lib.so",)
build._prebuilt_or_compiled("none.digest", "d1", ("lib.so",), compile_into, Path(sys.argv[1]))
"""


def child(cache: Path, wait_s: float) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(cache), str(wait_s)],
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "compiling\n"
    return proc


def test_a_build_killed_while_compiling_leaves_nothing_after_the_next(tmp_path):
    """SIGKILL half way (no handler runs): the next build removes the half-made folder and
    compiles anew (was: each kill left its partial folder in the cache for good; a
    runtime's, laid out the same way, up to ~100 MB)."""
    cache = tmp_path / "cache"
    proc = child(cache, 60)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    made = []
    found = build._prebuilt_or_compiled("none.digest", "d1", ("lib.so",), counting(made), cache)
    assert len(made) == 1 and found[0].read_text() == "binary"
    left = sorted(p.name for p in cache.iterdir())
    assert left == sorted([found[0].parent.name, found[0].parent.name + ".lock"]), left


def test_a_second_build_waits_for_the_first_and_takes_its_binary(tmp_path):
    """Two builds at once (two `auvtrack build --build-dir` of one Python): one compiles,
    the other waits and finds it made (was: both compiled, side by side)."""
    cache = tmp_path / "cache"
    proc = child(cache, 1.0)
    made = []
    start = time.monotonic()
    found = build._prebuilt_or_compiled("none.digest", "d1", ("lib.so",), counting(made), cache)
    assert proc.wait() == 0
    assert made == [] and found[0].read_text() == "binary"
    assert time.monotonic() - start > 0.5       # it waited for the first one
