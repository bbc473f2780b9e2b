"""Which SSP features each master acts on: every case of tests/master/sspcorpus run by our
master, by OSP libcosim (``--engine libcosim``'s worker) and by FMPy's ``simulate_ssp``, each
compared with our rows (which tests/master/test_master_ssp.py checks against the analytic
solution, fmpy.simulate_fmu or libcosim). For docs/master.md, "Compared with other masters".

    .venv/bin/python benchmarks/ssp_features.py [--json]

libcosim reads the case folder as it is (its FMUs named ``../fmus/X.fmu``); simulate_ssp
reads only archives, so it gets each case zipped with its FMUs under ``resources/``.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "tests" / "master")]

import fmu_kit  # noqa: E402
from mastertest_kit import read_csv  # noqa: E402

from auvtrack.engines.libcosim import simulate_libcosim  # noqa: E402
from master import simulate  # noqa: E402
from master.output.describe import describe_ssp  # noqa: E402

CORPUS = ROOT / "tests" / "master" / "sspcorpus"
RUNNER = ROOT / "tests" / "interop" / "fmpy_ssp_runner.py"
CASES = {  # case -> options of our run (the ones the case is about)
    "ssp2-parameters": {}, "ssp1-parameters": {}, "mapping": {}, "nested-connectors": {},
    "enumerations": {}, "dictionary": {}, "terminate": {}, "stop-time": {"fmu_stop_time": "none"},
}


def build_fmus(folder: Path) -> None:
    here = ROOT / "tests" / "master"
    for suffix, flags in {"": [], "_jump": ["-DJUMP_TO_STOP"], "_stops": ["-DSTOP_AT=0.5"]}.items():
        fmu_kit.compile_c_fmu(here / "sspfmu" / "params.c", here / "sspfmu" / "params.xml",
                              "ParamsC", folder, flags=flags, suffix=suffix)
    fmu_kit.compile_c_fmu(here / "cfmu" / "mastertest_c.c", here / "cfmu" / "modelDescription.xml",
                          "mastertest_c", folder)


def table(path: Path) -> dict[str, np.ndarray]:
    header, rows = read_csv(path)
    return {n: np.array([float(r[i]) for r in rows]) for i, n in enumerate(header)}


def compare(ours: dict, theirs: dict, inputs: set[str]) -> str:
    """'same' / 'differs: ...' over the columns both have. Both other masters have no row
    before the first step: their row k is our row k + 1, except for inputs in libcosim's
    and FMPy's rows, which hold the value the FMU stepped on (our row k)."""
    common = [n for n in ours if n in theirs and n != "time"]
    missing = [n for n in ours if n not in theirs and n != "time"]
    if not common:
        return f"no column of ours (it has {', '.join(theirs)[:120]})"
    mine, count = len(ours["time"]) - 1, len(theirs[common[0]])
    n = min(mine, count)
    rows = "" if count == mine else f" ({count} rows, ours {mine})"
    shift = {c: 0 if c in inputs else 1 for c in common}
    bad = [c for c in common if not np.allclose(ours[c][shift[c]:shift[c] + n], theirs[c][:n],
                                                rtol=0, atol=1e-9)]
    if bad:
        c = bad[0]
        return (f"differs in {', '.join(bad)}: {c} {theirs[c][:3].tolist()} vs ours "
                f"{ours[c][shift[c]:shift[c] + 3].tolist()}{rows}")
    return "same" + rows + (f" (no column {', '.join(missing)})" if missing else "")


def libcosim(folder: Path, out: Path, ours: dict, inputs: set[str]) -> str:
    try:
        r = simulate_libcosim(folder, out)
    except Exception as e:  # noqa: BLE001 - a measurement: any failure is its outcome
        return f"fails: {str(e).splitlines()[0][:160]}"
    return compare(ours, table(r.results_path), inputs)


def fmpy_ssp(folder: Path, work: Path, ours: dict, inputs: set[str], stop: float,
             step: float) -> str:
    archive = work / f"{folder.name}.ssp"
    with zipfile.ZipFile(archive, "w") as z:
        for f in folder.iterdir():
            text = f.read_bytes().replace(b'source="../fmus/', b'source="resources/')
            z.writestr(f.name, text)
        for fmu in (folder.parent / "fmus").glob("*.fmu"):
            z.write(fmu, f"resources/{fmu.name}")
    out = work / f"{folder.name}.npy"
    proc = subprocess.run([sys.executable, str(RUNNER), str(archive), str(out), str(stop),
                           str(step)], capture_output=True, text=True, cwd=ROOT, timeout=300,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
        return f"fails: {last[:160]}"
    rows = np.load(out)
    theirs = {n: np.asarray(rows[n], dtype=float) for n in rows.dtype.names}
    return compare(ours, theirs, inputs)


def main() -> None:
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        shutil.copytree(CORPUS, work, dirs_exist_ok=True)
        (work / "fmus").mkdir()
        build_fmus(work / "fmus")
        for case, options in CASES.items():
            folder = work / case
            r = simulate(folder, work / f"ours-{case}", warn=lambda m: None, **options)
            ours = table(r.results_path)
            inputs = {c.name for c in describe_ssp(folder).connectors if c.kind == "input"}
            results[case] = {
                "ours": "ends at t=%g (%s)" % (r.end_time, r.ended.split(" (")[0]) if r.ended else "runs",
                "libcosim": libcosim(folder, work / f"lib-{case}", ours, inputs),
                "simulate_ssp": fmpy_ssp(folder, work, ours, inputs, r.stop_time, r.step_size),
            }
    if "--json" in sys.argv:
        print(json.dumps(results, indent=2))
        return
    for case, row in results.items():
        print(f"{case}:")
        for who, outcome in row.items():
            print(f"  {who}: {outcome}")


if __name__ == "__main__":
    main()
