"""Each Python file an FMU carries has its bytecode beside it, so a process that loads the
FMU compiles none of the FMU's code (``fmus.runtime.bytecode``)."""
import importlib.util
import subprocess
import sys
import textwrap
import zipfile

import pytest

from fmus.runtime import bytecode


@pytest.mark.parametrize("model", ["Controller", "Estimator"])
def test_every_python_file_of_an_fmu_has_a_checked_hash_pyc_of_its_source(build_dir, model):
    with zipfile.ZipFile(build_dir / "fmus" / f"{model}.fmu") as zf:
        names = set(zf.namelist())
        ours = [n for n in names if n.endswith(".py") and not n.startswith("resources/python/")]
        assert len(ours) > 20
        for name in ours:
            pyc = zf.read(bytecode.cache_name(name))
            assert pyc[:4] == importlib.util.MAGIC_NUMBER, name
            assert int.from_bytes(pyc[4:8], "little") == 0b11, name  # hash-based, checked
            assert pyc[8:16] == importlib.util.source_hash(zf.read(name)), name


def test_an_fmu_instantiated_compiles_none_of_its_python(build_dir, tmp_path):
    """With bytecode writing off (as in a self-contained FMU's interpreter), an instance
    of the Estimator compiles no module of the FMU folder from source."""
    script = textwrap.dedent("""
        import sys
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        fmu, out = sys.argv[1], sys.argv[2]
        md = read_model_description(fmu)
        unzipped = extract(fmu, unzipdir=out)
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, instanceName='e',
                          modelIdentifier=md.coSimulation.modelIdentifier)
        slave.instantiate()
        slave.freeInstance()
    """)
    run = subprocess.run([sys.executable, "-B", "-v", "-c", script,
                          str(build_dir / "fmus" / "Estimator.fmu"), str(tmp_path / "fmu")],
                         capture_output=True, text=True, timeout=120,
                         env={"AUVTRACK_FMU_ISOLATE": "never", "PATH": "/usr/bin:/bin"})
    assert run.returncode == 0, run.stderr[-2000:]
    loaded = [line for line in run.stderr.splitlines()
              if line.startswith("# code object from") and str(tmp_path) in line]
    assert len(loaded) > 20
    from_source = [line for line in loaded if not line.rstrip("'").endswith(".pyc")]
    assert from_source == []


@pytest.mark.parametrize("mode", [bytecode.CHECKED, bytecode.UNCHECKED])
def test_compiled_in_memory_is_what_py_compile_writes(tmp_path, mode):
    """``bytecode.compiled`` (no temporary files) gives py_compile's bytes, for sources with
    an encoding declaration, a docstring and non-ASCII text too."""
    import py_compile
    sources = [b"x = 1\n", b'"""doc"""\ndef f(a, *, b=2):\n    return a + b\n',
               "# -*- coding: latin-1 -*-\ns = 'é'\n".encode("latin-1"),
               (bytecode.__file__ and open(bytecode.__file__, "rb").read())]
    for i, source in enumerate(sources):
        src, out = tmp_path / f"m{i}.py", tmp_path / f"m{i}.pyc"
        src.write_bytes(source)
        py_compile.compile(str(src), cfile=str(out), dfile=f"pkg/m{i}.py", doraise=True,
                           invalidation_mode=mode)
        assert bytecode.compiled(source, f"pkg/m{i}.py", mode) == out.read_bytes(), i


def test_compiled_refuses_a_timestamp_pyc_and_raises_on_bad_source():
    import py_compile
    with pytest.raises(ValueError, match="hash-based"):
        bytecode.compiled(b"x = 1\n", "m.py", py_compile.PycInvalidationMode.TIMESTAMP)
    with pytest.raises(SyntaxError):
        bytecode.compiled(b"def (:\n", "m.py")
