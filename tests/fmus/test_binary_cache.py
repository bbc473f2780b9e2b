"""The C binaries the FMUs carry are compiled once per machine (fmus.build's binary cache,
``auvtrack build`` keeps them in ``<cache_root>/binaries``), and a wheel's prebuilt ones
are taken as they are."""
from __future__ import annotations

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
    assert list((tmp_path / "cache").iterdir()) == []


def test_the_key_names_the_compiler(tmp_path, monkeypatch):
    key = build._compiler_key("d1")
    other_cc = tmp_path / "cc"
    other_cc.write_text("#!/bin/sh\n")
    other_cc.chmod(0o755)
    monkeypatch.setenv("CC", str(other_cc))
    assert build._compiler_key("d1") != key
