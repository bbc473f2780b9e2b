"""FMUs extracted once and reused (master/extracted.py): by the same FMU's later runs
and by a copy of it anywhere; switched off; a race of two processes; the oldest removed past
the size limit; a folder that cannot be written is one error naming it."""
from __future__ import annotations

import os
import shutil
import time
import zipfile
from pathlib import Path

import fmpy
import mastertest_kit as kit
import pytest

from master import MasterError, simulate
from master import extracted as ex


def system(fmus, folder):
    comps = [kit.component("Src", "source", inline=[("c", "Real", "2.0")]),
             kit.component("I", "integrator")]
    return kit.system_folder(folder, fmus, kit.ssd(comps, [kit.connection("Src.y", "I.u")]))


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A folder of extractions of this test's own, and the count of fmpy.extract calls."""
    folder = tmp_path / "extracted"
    monkeypatch.setenv(ex.ENVIRONMENT, str(folder))
    calls = []
    real = fmpy.extract
    monkeypatch.setattr(fmpy, "extract", lambda *a, **k: calls.append(a[0]) or real(*a, **k))
    return folder, calls


def extractions(folder):
    return sorted(p.name for p in folder.iterdir() if not p.name.endswith(ex.READY))


def test_later_runs_and_copies_reuse_the_extraction(fmus, tmp_path, cache):
    folder, calls = cache
    first = simulate(system(fmus, tmp_path / "a"), tmp_path / "out_a")
    assert len(calls) == 2 and len(extractions(folder)) == 2
    again = simulate(system(fmus, tmp_path / "b"), tmp_path / "out_b")   # copies of the FMUs
    assert len(calls) == 2 and len(extractions(folder)) == 2
    assert first.results_path.read_bytes() == again.results_path.read_bytes()


def test_an_ssp_archive_is_extracted_once_too(fmus, tmp_path, cache):
    """A .ssp's own files (its SSD, its FMUs) are extracted on its first run only; its
    copy elsewhere finds them again."""
    folder, calls = cache
    ssp = kit.zip_folder(system(fmus, tmp_path / "a").parent, tmp_path / "system.ssp")
    first = simulate(ssp, tmp_path / "out_a")
    made = extractions(folder)
    assert len(made) == 3 and len(calls) == 2          # the SSP and its two FMUs
    copy = shutil.copy(ssp, tmp_path / "copy.ssp")
    again = simulate(copy, tmp_path / "out_b")
    assert extractions(folder) == made and len(calls) == 2
    assert not list(folder.glob("*.part-*"))
    assert first.results_path.read_bytes() == again.results_path.read_bytes()


def test_switched_off_each_run_extracts_its_own(fmus, tmp_path, cache, monkeypatch):
    folder, calls = cache
    monkeypatch.setenv(ex.ENVIRONMENT, "off")
    for name in ("a", "b"):
        simulate(system(fmus, tmp_path / name), tmp_path / f"out_{name}")
    assert len(calls) == 4 and not folder.exists()


def test_the_fingerprint_is_the_contents(fmus, tmp_path):
    copy = shutil.copy(fmus["source"], tmp_path / "copy.fmu")
    with zipfile.ZipFile(fmus["source"]) as a, zipfile.ZipFile(copy) as b, \
            zipfile.ZipFile(fmus["gain"]) as c:
        assert ex.fingerprint(a) == ex.fingerprint(b) != ex.fingerprint(c)


def test_a_race_keeps_one_extraction_and_no_part(fmus, tmp_path):
    root = tmp_path / "root"
    with zipfile.ZipFile(fmus["source"]) as archive:
        target = root / ex.fingerprint(archive)

        def other_process_first(folder):   # the other process renames its copy first
            fmpy.extract(fmus["source"], folder)
            shutil.copytree(folder, target)
        found = ex.extracted(archive, root, other_process_first)
    assert found == target and (target / "modelDescription.xml").is_file()
    assert sorted(p.name for p in root.iterdir()) == [target.name, target.name + ex.READY]


def test_past_the_limit_the_least_recently_used_go(fmus, tmp_path, monkeypatch):
    root = tmp_path / "root"
    old = time.time() - 2 * ex.KEEP_S
    made = []
    for kind in ("source", "gain", "integrator"):
        with zipfile.ZipFile(fmus[kind]) as archive:
            made.append(ex.extracted(archive, root, lambda f, k=kind: fmpy.extract(fmus[k], f)))
        os.utime(made[-1].with_name(made[-1].name + ex.READY), (old, old))
    os.utime(made[0].with_name(made[0].name + ex.READY))   # the first used again just now
    (root / "x.part-left").mkdir()
    os.utime(root / "x.part-left", (old, old))              # a killed extraction's leftover
    monkeypatch.setattr(ex, "MAX_BYTES", ex._size(made[0]) + 1)
    with zipfile.ZipFile(fmus["probe"]) as archive:
        newest = ex.extracted(archive, root, lambda f: fmpy.extract(fmus["probe"], f))
    assert sorted(extractions(root)) == sorted([made[0].name, newest.name])


def test_a_folder_that_cannot_be_written_is_one_error(fmus, tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(ex.ENVIRONMENT, str(blocker / "extracted"))
    with pytest.raises(MasterError) as e:
        simulate(system(fmus, tmp_path / "a"), tmp_path / "out")
    assert f"cannot extract the FMU into {blocker / 'extracted'}" in str(e.value)
    assert "AUVTRACK_FMU_CACHE" in str(e.value)


def test_the_default_folder_is_in_the_user_cache(monkeypatch, tmp_path):
    monkeypatch.delenv(ex.ENVIRONMENT, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert ex.cache_root() == tmp_path / "auvtrack" / "fmus-extracted"


def test_a_ready_extraction_is_used_where_its_mark_cannot_be_touched(fmus, tmp_path, cache,
                                                                       monkeypatch):
    """A read-only folder of extractions (a CI image's), or one whose marks another user
    made: the extraction is there whole, so the run uses it (was: 'cannot extract the FMU
    into ...: Read-only file system', from touching the mark)."""
    folder, calls = cache
    first = simulate(system(fmus, tmp_path / "a"), tmp_path / "out_a")
    real = os.utime

    def read_only(path, *args, **kwargs):
        if str(path).startswith(str(folder)):
            raise OSError(30, "Read-only file system", str(path))
        return real(path, *args, **kwargs)
    monkeypatch.setattr(os, "utime", read_only)
    again = simulate(system(fmus, tmp_path / "b"), tmp_path / "out_b")
    assert len(calls) == 2
    assert first.results_path.read_bytes() == again.results_path.read_bytes()


def test_extractions_get_the_umask_mode_for_a_shared_folder(fmus, tmp_path):
    """Users who share AUVTRACK_FMU_CACHE read each other's extractions: a folder has the
    mode the umask gives, as mkdir's (was tempfile's 0700: another user's run found the
    extraction ready and could not read it)."""
    old = os.umask(0o022)
    try:
        with zipfile.ZipFile(fmus["source"]) as archive:
            found = ex.extracted(archive, tmp_path / "root",
                                 lambda f: fmpy.extract(fmus["source"], f))
    finally:
        os.umask(old)
    assert found.stat().st_mode & 0o777 == 0o755


@pytest.mark.parametrize("where", ["cache", "off"])
def test_a_full_disk_is_named_as_the_folder_it_fills(fmus, tmp_path, cache, monkeypatch, where):
    """No space left while extracting: an error naming the folder being written, not the
    FMU (was 'cannot read the FMU: [Errno 28] No space left on device'), and no partial
    extraction left."""
    folder, _ = cache
    if where == "off":
        monkeypatch.setenv(ex.ENVIRONMENT, "off")

    def full(fmu, dest, *args, **kwargs):
        (Path(dest) / "half").write_text("x")
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(fmpy, "extract", full)
    with pytest.raises(MasterError) as e:
        simulate(system(fmus, tmp_path / "a"), tmp_path / "out")
    assert "cannot extract the FMU into" in str(e.value), str(e.value)
    assert "No space left on device" in str(e.value) and "cannot read" not in str(e.value)
    if where == "cache":
        assert str(folder) in str(e.value) and not list(folder.glob("*.part-*"))
