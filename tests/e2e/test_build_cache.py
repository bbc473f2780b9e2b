"""The per-user build cache does not grow without bound (auvtrack.build.prune_cache): a new
build into it removes the builds of other versions, venvs or installed packages that were
not used within a day and are not among the two used last, then the runtimes that no build
links any more. Before, every one stayed (~340 MB each; 15 GB after a day here)."""
from __future__ import annotations

import fcntl
import os
import time

from auvtrack import build as build_module
from auvtrack.build import KEEP_BUILDS, KEEP_S, prune_cache

OLD = time.time() - 2 * KEEP_S


def cached_build(root, name, used=None, runtime=None):
    """A build folder as build() leaves it, last used at ``used``; its runtime/ a hard
    link of ``runtime``'s runtime.json."""
    folder = root / name
    (folder / "fmus").mkdir(parents=True)
    (folder / "fmus" / "Target.fmu").write_bytes(b"x" * 100)
    (folder / ".stamp").write_text("digest\n")
    if runtime is not None:
        (folder / "runtime").mkdir()
        os.link(runtime / "runtime.json", folder / "runtime" / "runtime.json")
    if used is not None:
        os.utime(folder / ".stamp", (used, used))
    return folder


def runtime_entry(root, name, made=OLD):
    entry = root / "runtimes" / name
    entry.mkdir(parents=True)
    (entry / "runtime.json").write_text("{}")
    os.utime(entry, (made, made))
    return entry


def test_old_builds_and_the_runtimes_only_they_used_go(tmp_path, monkeypatch):
    monkeypatch.setattr(build_module, "runtime_cache", lambda: tmp_path / "runtimes")
    kept_runtime = runtime_entry(tmp_path, "r-kept")
    orphan_runtime = runtime_entry(tmp_path, "r-orphan")
    fresh_runtime = runtime_entry(tmp_path, "r-fresh", made=time.time())
    old_runtime = runtime_entry(tmp_path, "r-old")
    current = cached_build(tmp_path, "0.1.0-" + "a" * 16, runtime=kept_runtime)
    today = [cached_build(tmp_path, f"0.0.9-{c * 16}", used=time.time() - 60 * i)
             for i, c in enumerate("bcd")]          # used within a day: kept, however many
    second = cached_build(tmp_path, "0.0.8-" + "e" * 16, used=OLD)    # not among the last
    stale = [cached_build(tmp_path, f"0.0.{i}-{c * 16}", used=OLD - 100 - i, runtime=old_runtime)
             for i, c in enumerate("f0")]
    other = tmp_path / "not-a-build"
    other.mkdir()
    assert len(today) > KEEP_BUILDS
    removed = prune_cache(current)
    assert sorted(removed) == sorted([second, *stale, old_runtime, orphan_runtime])
    for kept in (current, *today, other, kept_runtime, fresh_runtime):
        assert kept.is_dir(), kept


def test_the_builds_used_last_stay_however_old(tmp_path, monkeypatch):
    monkeypatch.setattr(build_module, "runtime_cache", lambda: tmp_path / "runtimes")
    current = cached_build(tmp_path, "0.1.0-" + "a" * 16)
    last = [cached_build(tmp_path, f"0.0.9-{c * 16}", used=OLD - i) for i, c in enumerate("bc")]
    older = cached_build(tmp_path, "0.0.8-" + "d" * 16, used=OLD - 10)
    assert len(last) == KEEP_BUILDS
    assert prune_cache(current) == [older]
    assert all(b.is_dir() for b in last)


def test_a_build_being_made_stays(tmp_path, monkeypatch):
    monkeypatch.setattr(build_module, "runtime_cache", lambda: tmp_path / "runtimes")
    current = cached_build(tmp_path, "0.1.0-" + "a" * 16)
    for c in "bc":
        cached_build(tmp_path, f"0.1.0-{c * 16}", used=OLD + 10)
    busy = cached_build(tmp_path, "0.0.1-" + "e" * 16, used=OLD)
    with open(busy / ".lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        assert prune_cache(current) == []
    assert busy.is_dir()


def test_a_new_build_into_the_cache_prunes_it_and_a_reuse_marks_it_used(tmp_path, monkeypatch):
    """build() itself (its FMU build replaced by a stand-in that writes what a build leaves)."""
    from auvtrack import scenario

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    root = tmp_path / "auvtrack"

    def stand_in(build_dir, tool_coupled):
        for variant in scenario.VARIANTS:
            build_module.ssp_path(build_dir, variant).write_bytes(b"PK")
        (build_dir / ".stamp").write_text(build_module.source_digest(tool_coupled) + "\n")

    monkeypatch.setattr(build_module, "_build", stand_in)
    old = [cached_build(root, f"0.0.{i}-{c * 16}", used=OLD - i) for i, c in enumerate("bcd")]
    ssp = build_module.build()
    assert ssp.is_file() and not old[-1].exists() and all(b.is_dir() for b in old[:-1])
    stamp = ssp.parent / ".stamp"
    os.utime(stamp, (OLD, OLD))
    assert build_module.build() == ssp                       # up to date: reused
    assert time.time() - stamp.stat().st_mtime < 60          # and marked used
