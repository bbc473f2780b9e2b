"""A file-size limit (`ulimit -f`: EFBIG, SIGXFSZ ignored) or a full disk while `auvtrack
run` records: one clear line, exit 1, and what was written kept as
results.incomplete.<ext>, a valid file of its format (issue 17)."""
from __future__ import annotations

import csv
import os
import re
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

ROOT = Path(__file__).resolve().parents[2]


def command(ssp, out, fmt) -> list[str]:
    return [sys.executable, "-m", "auvtrack.cli", "run", str(ssp), "--out", str(out), "--format",
            fmt, "--no-progress", "--no-report"]


def kept_times(path: Path) -> list[float]:
    if path.suffix == ".csv":
        with open(path, newline="") as f:
            return [float(row["time"]) for row in csv.DictReader(f)]
    return pq.read_table(path).column("time").to_pylist()


def check(proc, out: Path, fmt: str, why: str) -> list[float]:
    """One error line saying ``why`` and what was kept; only the kept file in ``out``."""
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    kept = out / f"results.incomplete.{fmt}"
    match = re.fullmatch(rf"auvtrack: error: cannot write {re.escape(str(out))}/results\.{fmt}: "
                         rf"{re.escape(why)} \(results up to t=(\S+) kept in "
                         rf"{re.escape(str(kept))}\)\n", proc.stderr)
    assert match, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == [kept.name]   # no temporary file
    times = kept_times(kept)
    assert times[0] == 0.0 and times[-1] == float(match[1])
    assert times == [k / 10 for k in range(len(times))]            # every row up to there
    return times


# the CSV grows by about 1 kB per row; a Parquet block of 8192 rows is about 2.9 MB, and
# is begun only with room for its uncompressed size (3.8 MB) and the footer
LIMITS = {"csv": 3 << 20, "parquet": 5 << 20}


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_a_file_size_limit_keeps_what_was_written(build_dir, tmp_path, fmt):
    """The limit meets the results file: the run is of the SSP folder (an archive is
    extracted first), its FMUs' extractions made beforehand (a self-contained FMU carries
    files larger than the limit)."""
    limit = LIMITS[fmt]
    ssp = build_dir / "paper"
    warm = subprocess.run([*command(ssp, tmp_path / "warm", fmt), "--stop-time", "0.1"],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert warm.returncode == 0, warm.stderr

    def ulimit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    out = tmp_path / "out"
    proc = subprocess.run(command(ssp, out, fmt), cwd=ROOT, capture_output=True, text=True,
                          preexec_fn=ulimit, timeout=300)
    times = check(proc, out, fmt, "File too large (the file-size limit, ulimit -f)")
    assert (out / f"results.incomplete.{fmt}").stat().st_size <= limit
    assert len(times) == (8192 if fmt == "parquet" else len(times)) and len(times) > 1000


def _mount_works(folder: Path) -> bool:
    if shutil.which("unshare") is None:
        return False
    folder.mkdir()
    probe = subprocess.run(["unshare", *_UNSHARE, "--", "sh", "-c",
                            f"mount -t tmpfs -o size=1m none {folder}"], capture_output=True)
    return probe.returncode == 0


_UNSHARE = ["--mount"] if os.geteuid() == 0 else ["--mount", "--map-root-user"]


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_a_full_disk_keeps_what_was_written(paper_ssp, tmp_path, fmt):
    """The output folder on a small tmpfs, mounted in a mount namespace of the run's own."""
    disk = tmp_path / "disk"
    if not _mount_works(disk):
        pytest.skip("cannot mount a tmpfs in a mount namespace here (unshare)")
    out, copy = disk / "out", tmp_path / "copy"
    script = (f"mount -t tmpfs -o size={LIMITS[fmt]} none {disk} || exit 99; "
              f"{' '.join(command(paper_ssp, out, fmt))}; code=$?; "
              f"cp -a {out} {copy}; exit $code")
    proc = subprocess.run(["unshare", *_UNSHARE, "--", "sh", "-c", script], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode != 99, proc.stderr
    proc.stderr = proc.stderr.replace(str(out), str(copy))   # the same files, copied out
    times = check(proc, copy, fmt, "No space left on device")
    assert len(times) > 1000


def test_a_file_size_limit_while_extracting_the_ssp_names_the_archive(paper_ssp, tmp_path):
    """paper.ssp holds FMUs larger than the limit: extracting it (into a folder of
    extractions that has none of it yet) fails, and the error says so (not the output
    folder's fault); nothing half-extracted is left to be taken for an extraction."""
    limit = 1 << 20

    def ulimit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    out, cache = tmp_path / "out", tmp_path / "extractions"
    proc = subprocess.run(command(paper_ssp, out, "csv"), cwd=ROOT, capture_output=True,
                          text=True, preexec_fn=ulimit, timeout=300,
                          env={**os.environ, "AUVTRACK_FMU_CACHE": str(cache)})
    assert proc.returncode == 1
    assert re.fullmatch(rf"auvtrack: error: {re.escape(str(paper_ssp))}: cannot extract it "
                        rf"into {re.escape(str(cache))}/\S+: File too large\n",
                        proc.stderr), proc.stderr
    assert not out.exists() or list(out.iterdir()) == []
    assert list(cache.iterdir()) == []
