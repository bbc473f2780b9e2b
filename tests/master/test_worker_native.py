"""A worker's steps in C (``master.workers.native``, ``stepper.c``): used wherever the FMU's
functions are C functions, the results byte for byte those of the Python loop and of a
serial run, the Python loop when asked for or when the library cannot be compiled."""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import mastertest_kit as kit
import pytest

from master import simulation, simulate
from master.workers import native, remote

pytestmark = pytest.mark.skipif(remote.available() is not None, reason=str(remote.available()))

# every exchanged type crosses the process boundary both ways: Src -> P (probe: Real,
# Integer, Boolean) -> G -> I -> C (the C FMU) -> S; P, I and C in workers
COMPONENTS = [kit.component("Src", "source", inline=[("c", "Real", "2.0")]),
              kit.component("P", "probe"), kit.component("G", "gain"),
              kit.component("I", "integrator", inline=[("x0", "Real", "1.0")]),
              kit.component("C", "c", inline=[("k", "Real", "3")]),
              kit.component("S", "stepper")]
LINKS = [kit.connection("Src.y", "P.ri"), kit.connection("Src.n", "P.ii"),
         kit.connection("Src.flag", "P.bi"), kit.connection("P.ro", "G.u"),
         kit.connection("G.y", "I.u"), kit.connection("I.x", "C.u"),
         kit.connection("P.bo", "C.b_in"), kit.connection("C.y", "S.u")]
PARALLEL = ["P", "I", "C"]


@pytest.fixture
def seen(monkeypatch) -> list:
    """Every RemoteFmu that ``simulate`` starts."""
    made = []

    class Recorded(remote.RemoteFmu):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)
    monkeypatch.setattr(simulation, "RemoteFmu", Recorded)
    return made


class Loops:
    """``simulate``'s progress: after step 5, which loop made each worker's last step."""

    def __init__(self, workers: list):
        self.workers, self.n, self.loops = workers, 0, None

    def __call__(self, total: int) -> "Loops":
        return self

    def update(self, n: int) -> None:
        self.n += n
        if self.n == 5:
            self.loops = {w.name: w.stepping() for w in self.workers}

    def close(self) -> None:
        pass


def run(path: Path, out: Path, workers: list) -> tuple[bytes, dict]:
    workers.clear()
    loops = Loops(workers)
    result = simulate(path, out, parallel=PARALLEL, progress=loops)
    assert result.parallel == PARALLEL
    return result.results_path.read_bytes(), loops.loops


def test_workers_step_in_c_with_the_python_loops_results(fmus, tmp_path, seen, monkeypatch):
    path = kit.system_folder(tmp_path / "sys", fmus, kit.ssd(COMPONENTS, LINKS))
    serial = simulate(path, tmp_path / "serial", parallel=()).results_path.read_bytes()
    in_c, loops = run(path, tmp_path / "c", seen)
    assert loops == {"P": "C", "I": "C", "C": "C"}
    monkeypatch.setenv(native.ENVIRONMENT, "python")
    in_python, loops = run(path, tmp_path / "python", seen)
    assert loops == {"P": "Python", "I": "Python", "C": "Python"}
    assert in_c == in_python == serial
    assert kit.column(tmp_path / "c" / "results.csv", "S.x")[-1] > 3.0  # the values did travel


def test_a_library_that_cannot_be_compiled_leaves_the_python_loop(fmus, tmp_path, seen,
                                                                  monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "false")  # a compiler that always fails
    folder = tmp_path / "cache" / "auvtrack" / "native"
    folder.mkdir(parents=True)
    stale, fresh = folder / "stepper-old.so.x.part", folder / "stepper-new.so.y.part"
    for part, age in ((stale, 7200), (fresh, 60)):  # a compilation killed 2 h ago, a running one
        part.write_bytes(b"half")
        os.utime(part, (time.time() - age, time.time() - age))
    path = kit.system_folder(tmp_path / "sys", fmus, kit.ssd(COMPONENTS, LINKS))
    results, loops = run(path, tmp_path / "out", seen)
    assert loops == {"P": "Python", "I": "Python", "C": "Python"}
    [failed] = folder.glob("stepper-*.failed")
    assert "false exited with 1" in failed.read_text()
    assert list(folder.glob("*.part")) == [fresh]  # its own removed, and the stale one
    made = failed.stat().st_mtime_ns   # remembered for this source and this compiler:
    time.sleep(0.01)
    assert native.library() is None and failed.stat().st_mtime_ns == made   # not tried again
    assert results == simulate(path, tmp_path / "serial", parallel=()).results_path.read_bytes()
    monkeypatch.delenv("CC")   # another compiler (cc) tries again, and compiles it
    assert native.library() is not None and list(folder.glob("*.part")) == [fresh]


@pytest.mark.parametrize("script", ["sleep 30", "kill -KILL $$"])
def test_a_compilation_that_did_not_finish_is_tried_again(tmp_path, monkeypatch, script):
    """Over the time limit (a busy machine) or killed by a signal: no verdict on the source,
    so no ``.failed`` (before, one slow compilation turned the C loops off for good); and
    the compiler's temporary files go with it (a killed gcc left its cc*.s in $TMPDIR)."""
    from master import native as compiled

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(compiled, "_COMPILE_S", 1.0)
    temporary = tmp_path / "compiler_tmp"
    temporary.mkdir()
    monkeypatch.setenv("TMPDIR", str(temporary))
    monkeypatch.setattr(tempfile, "tempdir", str(temporary))
    cc = tmp_path / "cc"
    cc.write_text(f'#!/bin/sh\necho half > "$TMPDIR/ccX.s"\n{script}\n')
    cc.chmod(0o755)
    monkeypatch.setenv("CC", str(cc))
    assert native.library() is None
    folder = tmp_path / "cache" / "auvtrack" / "native"
    assert list(folder.glob("*.failed")) == [] and list(folder.glob("*.part")) == []
    assert list(temporary.iterdir()) == []   # and nothing in $TMPDIR
    monkeypatch.delenv("CC")
    assert native.library() is not None
