"""Self-contained FMUs (docs/design.md, "Self-contained FMUs") as a machine without our
Python meets them: the C host (auvtrack/check/hosts/fmi2_host.c) in a mount namespace that
hides every Python of this machine, the checkout, its venv and the build folders (as root;
skipped with the reason otherwise), with an empty environment from /; no build path inside
an FMU; the six FMUs in one process in any order; an FMU of another runtime, a host with
other package versions: in a worker process, or with AUVTRACK_FMU_ISOLATE=never one
fmi2Error naming both sides; an older glibc: one fmi2Error. Tool-coupled FMUs
(``--tool-coupled``) are today's."""
from __future__ import annotations

import glob
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmu_kit
import pytest
from fmpy import read_model_description

import fmus
from auvtrack.paths import cache_root
from fmus.build import SLAVES
from fmus.python_config import FILE, parse, render

MODELS = list(SLAVES)
CHECKOUT = Path(fmus.__file__).resolve().parents[1]
STEPS = "200"
# mount a tmpfs over each folder given before "--", then run the rest with env -i from /
HIDE = ('mount --make-rprivate / || exit 97; while [ "$1" != -- ]; do '
        'mount -t tmpfs none "$1" || exit 97; shift; done; shift; cd / && exec env -i "$@"')


def hidden_folders(*more: Path) -> list[str]:
    """This machine's Pythons, the checkout, its venv, the build cache and ``more``: the
    outermost of those that exist."""
    base = Path(sys.base_prefix).resolve()
    found = [base, *([base.parents[1]] if base.parent.name == "versions" else []),
             Path(sys.prefix).resolve(), CHECKOUT, cache_root(), *more,
             *map(Path, glob.glob("/usr/lib/python3*") + glob.glob("/usr/local/lib/python3*"))]
    folders = {p for p in found if p.is_dir()}
    return sorted(str(p) for p in folders if not any(p != q and p.is_relative_to(q)
                                                      for q in folders))


def hidden(command: list, *more: Path) -> subprocess.CompletedProcess:
    return subprocess.run(["unshare", "-m", "sh", "-c", HIDE, "sh", *hidden_folders(*more),
                           "--", *map(str, command)], capture_output=True, text=True,
                          timeout=600)


@pytest.fixture(scope="module")
def namespace():
    """Skip unless this process may make a mount namespace (root, unshare)."""
    if not shutil.which("unshare"):
        pytest.skip("no unshare (util-linux): cannot hide this machine's Pythons")
    proc = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs none /mnt"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot make a mount namespace (needs root): {proc.stderr.strip()}")


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    return fmu_kit.compile_c_host(tmp_path_factory.mktemp("sc_host"))


def unzip_all(build: Path, dest: Path) -> dict[str, Path]:
    folders = {}
    for model in MODELS:
        with zipfile.ZipFile(build / "fmus" / f"{model}.fmu") as zf:
            zf.extractall(dest / model)
        folders[model] = dest / model
    return folders


@pytest.fixture(scope="module")
def unzipped(build_dir, tmp_path_factory) -> dict[str, Path]:
    return unzip_all(build_dir, tmp_path_factory.mktemp("sc_unzipped"))


def outputs(folder: Path) -> list[str]:
    md = read_model_description(str(folder))
    vrs = [str(v.valueReference) for v in md.modelVariables
           if v.causality == "output" and v.type == "Real"]
    return ["--real", ",".join(vrs)]


def common_reals(folders) -> list[str]:
    """--real with the Real value references every FMU of ``folders`` has."""
    common = None
    for folder in folders:
        vrs = {v.valueReference for v in read_model_description(str(folder)).modelVariables
               if v.type == "Real"}
        common = vrs if common is None else common & vrs
    return ["--real", ",".join(map(str, sorted(common)))]


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_runs_where_no_python_is_seen_with_the_numbers_of_a_tool_coupled_fmu(
        model, namespace, host, unzipped, build_dir, tool_coupled_dir, tmp_path):
    alone = hidden([host, "--steps", STEPS, *outputs(unzipped[model]), unzipped[model]],
                   build_dir, tool_coupled_dir)
    assert alone.returncode == 0, alone.stderr[-2000:]
    with zipfile.ZipFile(tool_coupled_dir / "fmus" / f"{model}.fmu") as zf:
        zf.extractall(tmp_path / model)
    today = fmu_kit.run_c_host(host, [tmp_path / model], "--steps", STEPS,
                               *outputs(tmp_path / model))
    assert today.returncode == 0, today.stderr[-2000:]
    assert alone.stdout == today.stdout and f"{model}_1 t=20" in alone.stdout


@pytest.mark.slow
def test_no_path_of_the_build_machine_inside(build_dir):
    paths = {str(Path(sys.base_prefix).resolve()), str(Path(sys.prefix).resolve()),
             str(CHECKOUT), str(build_dir)}
    for model in MODELS:
        with zipfile.ZipFile(build_dir / "fmus" / f"{model}.fmu") as zf:
            found = [(info.filename, path) for info in zf.infolist()
                     for data in [zf.read(info)] for path in paths if path.encode() in data]
        assert not found, f"{model}: {found[:5]}"


@pytest.mark.slow
def test_six_in_one_process_in_either_order_give_what_each_gives_alone(namespace, host,
                                                                        unzipped, build_dir):
    reals = common_reals(unzipped.values())   # the host prints the same VRs of every FMU

    def run(models):
        proc = hidden([host, "--steps", STEPS, *reals, *(unzipped[m] for m in models)],
                      build_dir)
        assert proc.returncode == 0, proc.stderr[-2000:]
        return proc.stdout.splitlines()

    alone = [line for m in MODELS for line in run([m])]
    for order in (MODELS, MODELS[::-1]):
        assert sorted(run(order)) == sorted(alone)


def test_every_member_is_stored_readable_by_every_user(build_dir, tool_coupled_dir):
    """Info-ZIP's unzip and bsdtar give each file its stored mode: an FMU that one user
    unpacked must be readable by another (zipfile.writestr stores 0600)."""
    for build in (build_dir, tool_coupled_dir):
        for fmu in sorted((build / "fmus").glob("*.fmu")):
            with zipfile.ZipFile(fmu) as zf:
                modes = {info.filename: info.external_attr >> 16 for info in zf.infolist()}
            bad = {name: oct(mode) for name, mode in modes.items()
                   if mode not in (0o100644, 0o100755)}
            assert not bad, f"{fmu}: {dict(list(bad.items())[:5])}"
            assert modes["modelDescription.xml"] == 0o100644
            binaries = [n for n in modes if n.startswith("binaries/linux64/")]
            assert binaries and all(modes[n] == 0o100755 for n in binaries
                                    if not n.endswith(".so")), fmu


def test_one_after_another_each_folder_removed_after_its_run(build_dir, tmp_path):
    """A C host that extracts each FMU, runs it, frees it, unloads it and removes its
    folder before the next: the interpreter the first FMU started must not keep needing
    that folder (the Sonar's numpy through the Target, which carries none, to the
    Estimator; the Estimator's stdlib to the EkfEstimator's scipy)."""
    exe = tmp_path / "one_by_one_host"
    subprocess.run([fmu_kit.cc(), "-Wall", "-Werror", "-o", str(exe),
                    str(Path(__file__).with_name("one_by_one_host.c")), "-ldl"], check=True)
    order = ["Sonar", "Target", "Estimator", "EkfEstimator", "Vehicle", "Controller",
             "Target"]
    folders = []
    for k, model in enumerate(order):
        with zipfile.ZipFile(build_dir / "fmus" / f"{model}.fmu") as zf:
            zf.extractall(tmp_path / f"{k}-{model}")
        folders.append(tmp_path / f"{k}-{model}")
    proc = subprocess.run([exe, *folders], capture_output=True, text=True, env={}, cwd="/",
                          timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-2000:]
    assert proc.stdout.split() == [word for m in order for word in (m, "ok")]
    assert not any(folder.exists() for folder in folders)


def with_config(folder: Path, dest: Path, **keys) -> Path:
    """A copy of the unzipped FMU ``folder`` whose configuration has ``keys`` replaced."""
    shutil.copytree(folder, dest, symlinks=True)
    cfg = dest / "resources" / FILE
    cfg.write_text(render({**parse(cfg.read_text()), **keys}))
    return dest


def test_another_runtime_in_the_process_runs_in_a_worker_or_is_refused_naming_both(
        host, unzipped, tmp_path):
    digest = parse((unzipped["Sonar"] / "resources" / FILE).read_text())["runtime"]
    same = with_config(unzipped["Sonar"], tmp_path / "same")
    other = with_config(unzipped["Sonar"], tmp_path / "other", runtime="0123456789abcdef")
    joined = fmu_kit.run_c_host(host, [unzipped["Target"], same], "--steps", "3")
    assert joined.returncode == 0, joined.stderr     # the same runtime, elsewhere: joins
    isolated = fmu_kit.run_c_host(host, [unzipped["Target"], other], "--steps", "3")
    assert isolated.returncode == 0, isolated.stderr  # another: in a worker process
    assert isolated.stdout == joined.stdout
    refused = fmu_kit.run_c_host(host, [unzipped["Target"], other], "--steps", "3",
                                 env={"AUVTRACK_FMU_ISOLATE": "never"})
    assert refused.returncode != 0
    assert refused.stderr.count("different runtimes cannot share a process") == 1
    assert "AUVTRACK_FMU_ISOLATE is never" in refused.stderr
    for name in (digest, "0123456789abcdef", str(unzipped["Target"]), str(other)):
        assert name in refused.stderr, refused.stderr


def test_an_older_glibc_than_the_runtime_needs_is_refused(host, unzipped, tmp_path):
    fmu = with_config(unzipped["Target"], tmp_path / "future", glibc="99.0")
    proc = fmu_kit.run_c_host(host, [fmu], "--steps", "1")
    assert proc.returncode != 0 and "needs glibc 99.0 or newer" in proc.stderr, proc.stderr


CLASH = """
import sys
import numpy
from fmpy import read_model_description
from auvtrack.check.fmu_instance import Instance, InstantiateError
numpy.__version__ = "1.0.0"      # as if the host had imported another numpy
try:
    Instance(sys.argv[1], read_model_description(sys.argv[1]), "clash")
    print("instantiated")
except InstantiateError as e:
    print(e)
"""


@pytest.mark.parametrize("isolate", ["auto", "never"])
def test_a_python_host_with_another_numpy_gets_a_worker_or_is_refused_naming_both(
        unzipped, isolate):
    carried = parse((unzipped["Sonar"] / "resources" / FILE).read_text())["package"]
    proc = subprocess.run([sys.executable, "-c", CLASH, str(unzipped["Sonar"])],
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "AUVTRACK_FMU_ISOLATE": isolate})
    assert proc.returncode == 0, proc.stderr
    if isolate == "auto":
        assert proc.stdout.strip() == "instantiated", proc.stdout
    else:
        assert f"has numpy 1.0.0 imported, but this FMU was built with {carried[0]}" \
            in proc.stdout, proc.stdout


def test_declared_self_contained_without_a_windows_binary(unzipped):
    for folder in unzipped.values():
        md = (folder / "modelDescription.xml").read_text()
        assert 'needsExecutionTool="false"' in md
        assert not (folder / "binaries" / "win64").exists()
        assert (folder / "resources" / "auvtrack_runtime.txt").is_file()


def test_tool_coupled_fmus_are_todays(tool_coupled_dir, build_dir):
    for model in MODELS:
        with zipfile.ZipFile(tool_coupled_dir / "fmus" / f"{model}.fmu") as zf:
            names = zf.namelist()
            config = parse(zf.read(f"resources/{FILE}").decode())
            md = zf.read("modelDescription.xml").decode()
        assert 'needsExecutionTool="true"' in md
        assert not any(n.startswith("resources/python/") for n in names)
        assert config["home"] == sys.base_prefix and "runtime" not in config
        assert (tool_coupled_dir / "fmus" / f"{model}.fmu").stat().st_size < 2e6
    assert tool_coupled_dir.name != build_dir.name or tool_coupled_dir != build_dir
