"""The FMU build's C compiler (fmus.compiler.find_cc): ``$CC`` is a command line, as make
and the master's own compiled loops (master/native.py) take it."""
from __future__ import annotations

import shutil

import pytest

from fmus import build
from fmus.compiler import FmuBuildError, find_cc

GCC = shutil.which("gcc") or shutil.which("cc")
needs_cc = pytest.mark.skipif(GCC is None, reason="no C compiler")


@needs_cc
def test_cc_is_split_as_a_shell_splits_it(monkeypatch):
    monkeypatch.setenv("CC", f"{GCC} -O1 '-DNAME=a b'")
    assert find_cc() == [GCC, "-O1", "-DNAME=a b"]


@needs_cc
def test_without_cc_the_compiler_is_cc_or_gcc_on_the_path(monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    command = find_cc()
    assert len(command) == 1 and shutil.which(command[0])


@pytest.mark.parametrize("cc, message", [
    ("no-such-compiler -O2", r"\$CC='no-such-compiler -O2' is not found: 'no-such-compiler'"),
    ("gcc '-O2", r"\$CC=\"gcc '-O2\" is not a command line"),
])
def test_a_cc_that_cannot_run_is_a_build_error_naming_it(monkeypatch, cc, message):
    monkeypatch.setenv("CC", cc)
    with pytest.raises(FmuBuildError, match=message):
        find_cc()


@needs_cc
def test_a_cc_with_arguments_compiles_the_binaries(monkeypatch, tmp_path):
    # VehicleME's binary: the build's compile_native, without Python's headers
    monkeypatch.setenv("CC", f"{GCC} -DAUVTRACK_CC_ARGUMENT=1")
    library = build.compile_me_binary(tmp_path)
    assert library.is_file() and library.stat().st_size > 0


@needs_cc
def test_the_binary_cache_key_names_the_compilers_arguments(monkeypatch):
    monkeypatch.setenv("CC", GCC)
    plain = build._compiler_key("d1")
    monkeypatch.setenv("CC", f"{GCC} -m64")
    assert build._compiler_key("d1") != plain
