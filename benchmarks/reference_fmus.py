"""The master against fmpy on a folder of FMI 2.0 FMUs, e.g. the Modelica Reference FMUs.

Not a test (the project's tests must not read such a folder); run from the repository root:

    .venv/bin/python benchmarks/reference_fmus.py /work/shared/reference-fmus
    .venv/bin/python benchmarks/reference_fmus.py FOLDER --rtol 1e-6 --ssp-dir /tmp/ssps

For each FMU and each interface it has (CoSimulation, ModelExchange), a one-component SSP
(``SystemStructure.ssd`` with the FMU, ``implementation="CoSimulation"`` or
``"ModelExchange"``; for Model Exchange the master's ``Solver`` annotation, CVode with
``--rtol``) runs through the master's Python API (``master.simulate``, the outputs
recorded every step) and the same FMU through ``fmpy.simulate_fmu`` with the same
interface, start and stop time, step (the output interval) and, for Model Exchange, CVode
with the same relative tolerance and, by default, the same largest step (``--me-max-step
fmpy``: fmpy's (stop - start) / 50, given to the master's Solver annotation; ``step``: the
master's own default, the communication step). Inputs stay at their start values (neither
side sets them). Times and steps: the FMU's DefaultExperiment, else 0 .. 1 s; a step of
(stop - start) / 100 where it gives none; ``--stop-time`` and ``--step-size`` override.

Printed per FMU and interface: the largest absolute difference over the time points both
have, per output variable (Real, Integer, Boolean, Enumeration; Strings are not compared),
and whether it is within the tolerance:

* CoSimulation: both step the same FMU with the same communication points, so they must
  agree to ``--cs-tolerance`` (default 1e-12; the communication times differ only in their
  last bits: the master counts in nanoseconds, fmpy adds multiples of the step);
* ModelExchange: two integrations of the same equations with the same solver and
  tolerances (fmpy's ``CVodeSolver``, BDF, relative tolerance ``rtol``, absolute ``rtol``
  times each state's nominal; both stop it at every communication point). With the same
  largest step they take the same steps, and differ where the master's event handling or
  solver resets differ; with ``--me-max-step step`` they take different steps and each
  carries its own global error. Each is expected within a few tens of ``rtol`` of the
  solution (CVode bounds the local error per step; the global error grows with the
  steps), so the bound is ``--me-factor`` (default 100) x ``rtol`` x max(1, the largest
  |value| of the variable): a heuristic, not a guarantee. Discrete outputs fall under the
  same bound, which below 1 asks for equal values. To tell which side is off, a third run
  (fmpy, CVode at ``--ref-rtol``, default 1e-12) is a reference: its differences from
  the master and from fmpy are printed too.

A run that ends early (an FMU that asks to terminate) is compared up to the last time
both have. The last times must be equal, except that when the FMU ended the master's
run, fmpy's last row may be up to one step later: fmpy adds a row at the FMU's last
successful time, the master only when that time ends the macro step (else it ends at the
communication point the discarded step started from; docs/master.md, "An FMU that ends
the simulation"). A line per variable, then one per
case and a summary line. Exit status 0, whatever the differences (2 on a usage error).
"""
from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" '
      'xmlns:mst="urn:auvtrack:ssp:master"')
COMPARED = ("Real", "Integer", "Boolean", "Enumeration")  # the output types compared
CONNECTOR = ("Real", "Integer", "Boolean")  # those declared as ssd:Connectors


@dataclass
class Case:
    """One FMU under one interface: the experiment, the outcome, the differences."""

    fmu: str
    interface: str
    start: float
    stop: float
    step: float
    bound: str = ""
    diffs: list[tuple[str, float, float]] = field(default_factory=list)  # (var, diff, tol)
    reference: dict[str, tuple[float, float]] = field(default_factory=dict)  # var -> (ours, fmpy)
    ends: tuple[float, float] | None = None  # (master, fmpy) last times
    ended: str | None = None  # the master's SimulationResult.ended
    points: int = 0
    error: str | None = None

    @property
    def ends_ok(self) -> bool:
        if self.ends is None:
            return False
        late = self.ends[1] - self.ends[0]
        close = 1e-9 * max(1.0, abs(self.stop))
        return abs(late) <= close or (self.ended is not None and 0 < late <= self.step + close)

    @property
    def ok(self) -> bool:
        if self.error or not self.diffs:
            return False
        return self.ends_ok and all(d <= tol for _, d, tol in self.diffs)


def experiment(md, start: float | None, stop: float | None, step: float | None):
    de = md.defaultExperiment
    start = start if start is not None else float(de.startTime) if de and de.startTime else 0.0
    stop = stop if stop is not None else float(de.stopTime) if de and de.stopTime else start + 1.0
    step = step if step is not None else float(de.stepSize) if de and de.stepSize \
        else (stop - start) / 100
    return start, stop, step


def outputs(md) -> list:
    return [v for v in md.modelVariables if v.causality == "output" and v.type in COMPARED]


def write_ssp(folder: Path, fmu: Path, name: str, interface: str, md, start: float,
              stop: float, step: float, rtol: float, max_step: float | None = None) -> Path:
    """``folder/SystemStructure.ssd`` with the FMU copied beside it, as one component
    (Model Exchange: CVode at ``rtol``, steps of at most ``max_step``, else the master's
    default)."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(fmu, folder / fmu.name)
    conns = "".join(f'<ssd:Connector name="{escape(v.name)}" kind="output"><ssc:{v.type}/>'
                    "</ssd:Connector>" for v in outputs(md) if v.type in CONNECTOR)
    solver = ('<ssd:Annotations><ssc:Annotation type="org.auvtrack.master">'
              f'<mst:Solver method="cvode" relativeTolerance="{rtol!r}"'
              + (f' maxStep="{max_step!r}"' if max_step else "") + "/></ssc:Annotation>"
              "</ssd:Annotations>") if interface == "ModelExchange" else ""
    text = (f'<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription {NS} '
            f'version="1.0" name="{name}">\n<ssd:System name="system"><ssd:Elements>\n'
            f'<ssd:Component name="{name}" source="{fmu.name}" implementation="{interface}">'
            + (f"<ssd:Connectors>{conns}</ssd:Connectors>" if conns else "") + solver
            + "</ssd:Component>\n</ssd:Elements></ssd:System>\n"
            f'<ssd:DefaultExperiment startTime="{start!r}" stopTime="{stop!r}">'
            '<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>'
            f'<osp:FixedStepAlgorithm baseStepSize="{step!r}"/></osp:Algorithm></ssc:Annotation>'
            "</ssd:Annotations></ssd:DefaultExperiment>\n</ssd:SystemStructureDescription>\n")
    (folder / "SystemStructure.ssd").write_text(text)
    return folder / "SystemStructure.ssd"


def escape(text: str) -> str:
    return (text.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")
            .replace(">", "&gt;"))


def glob_literal(text: str) -> str:
    """``text`` as an fnmatch pattern matching only itself (the master's --record globs)."""
    return "".join(f"[{c}]" if c in "*?[" else c for c in text)


def on_grid(times: np.ndarray, start: float, step: float) -> np.ndarray:
    """The step index of each time, -1 off the grid."""
    k = np.rint((times - start) / step)
    return np.where(np.abs(times - (start + k * step)) <= 1e-9 * step, k, -1).astype(np.int64)


def last_per_index(times: np.ndarray, start: float, step: float) -> dict[int, int]:
    """Grid index -> the last row at that time (after an event, where a time repeats)."""
    return {int(k): i for i, k in enumerate(on_grid(times, start, step)) if k >= 0}


def differences(x: dict, y, columns: list[tuple[str, str]], start: float, step: float):
    """Per (column of x, column of y): the largest |x - y| over the grid times both have
    (nan: none), with y's values there; and how many times they share."""
    a = last_per_index(np.asarray(x["time"], dtype=float), start, step)
    b = last_per_index(np.asarray(y["time"], dtype=float), start, step)
    common = sorted(set(a) & set(b))
    ia, ib = [a[k] for k in common], [b[k] for k in common]
    found = []
    for cx, cy in columns:
        u = np.asarray(x[cx], dtype=float)[ia]
        w = np.asarray(y[cy], dtype=float)[ib]
        found.append((float(np.max(np.abs(u - w))) if common else math.nan, w))
    return found, len(common)


def compare(case: Case, ours: dict, theirs, reference, variables, name: str,
            tolerance) -> None:
    columns = [(f"{name}.{v.name}", v.name) for v in variables]
    found, case.points = differences(ours, theirs, columns, case.start, case.step)
    case.ends = (float(ours["time"][-1]), float(theirs["time"][-1]))
    for v, (diff, values) in zip(variables, found):
        case.diffs.append((v.name, diff, tolerance(values)))
    if reference is not None:
        mine, _ = differences(ours, reference, columns, case.start, case.step)
        fmpys, _ = differences(theirs, reference, [(v.name, v.name) for v in variables],
                               case.start, case.step)
        case.reference = {v.name: (m[0], f[0]) for v, m, f in zip(variables, mine, fmpys)}


def run_case(fmu: Path, md, interface: str, work: Path, args) -> Case:
    import fmpy
    import master

    start, stop, step = experiment(md, args.start_time, args.stop_time, args.step_size)
    case = Case(fmu.name, interface, start, stop, step)
    name = "".join(c if c.isalnum() or c == "_" else "_" for c in fmu.stem) or "fmu"
    variables = outputs(md)
    if interface == "CoSimulation":
        case.bound = f"|diff| <= {args.cs_tolerance:g}"

        def tolerance(_values):
            return args.cs_tolerance
    else:
        case.bound = f"|diff| <= {args.me_factor:g} x {args.rtol:g} x max(1, max|value|)"

        def tolerance(values):
            scale = float(np.max(np.abs(values))) if len(values) else 0.0
            return args.me_factor * args.rtol * max(1.0, scale)
    if not variables:
        case.error = "no output of a compared type"
        return case
    me = interface == "ModelExchange"
    max_step = (stop - start) / 50 if me and args.me_max_step == "fmpy" else None
    ssd = write_ssp(work / f"{name}-{interface}", fmu, name, interface, md, start, stop, step,
                    args.rtol, max_step)
    try:
        result = master.simulate(ssd, record=[f"{name}.{glob_literal(v.name)}"
                                              for v in variables], warn=lambda message: None)
    except Exception as e:  # noqa: BLE001 - reported in the table
        case.error = f"master: {one_line(e)}"
        return case
    case.ended = result.ended
    options = dict(fmi_type=interface, start_time=start, stop_time=stop, output_interval=step,
                   output=[v.name for v in variables])
    if me:
        options.update(solver="CVode", relative_tolerance=args.rtol, record_events=False)
    try:
        theirs = fmpy.simulate_fmu(str(fmu), **options)
        reference = fmpy.simulate_fmu(str(fmu), **{**options, "relative_tolerance":
                                                   args.ref_rtol}) if me else None
    except Exception as e:  # noqa: BLE001 - reported in the table
        case.error = f"fmpy: {one_line(e)}"
        return case
    compare(case, result.data, theirs, reference, variables, name, tolerance)
    return case


def one_line(e: Exception) -> str:
    text = str(e).strip()
    return f"{type(e).__name__}: {text.splitlines()[0] if text else ''}"


def report(cases: list[Case], ref_rtol: float) -> None:
    width = max([12, *(len(v) for c in cases for v, _, _ in c.diffs)])
    print(f"{'FMU':18} {'interface':14} {'variable':{width}} {'max |master - fmpy|':>20} "
          f"{'tolerance':>10}  {'verdict':10}  ModelExchange: max |x - reference| "
          f"(fmpy, rtol {ref_rtol:g}), x = master, fmpy")
    for c in cases:
        head = f"{c.fmu:18} {c.interface:14}"
        if c.error:
            print(f"{head} {'-':{width}} {'':>20} {'':>10}  not compared: {c.error}")
            continue
        for v, d, tol in c.diffs:
            ref = c.reference.get(v)
            print(f"{head} {v:{width}} {d:20.3e} {tol:10.1e}  "
                  f"{'within' if d <= tol else 'NOT within':10}"
                  + (f"  {ref[0]:.3e}, {ref[1]:.3e}" if ref else ""))
        end = f"last time master {c.ends[0]:g}, fmpy {c.ends[1]:g}"
        if c.ended:
            end += f" (the master's run ended early: {c.ended.split(' (')[0]})"
        print(f"{'':18} {'':14} {c.start:g}..{c.stop:g} s, step {c.step:g}: {c.points} common "
              f"time points; {end}{'' if c.ends_ok else ' DIFFERENT'}; {c.bound}: "
              f"{'OK' if c.ok else 'NOT OK'}")
    ok = sum(c.ok for c in cases)
    errors = sum(c.error is not None for c in cases)
    print(f"summary: {ok} of {len(cases)} FMU/interface cases within tolerance, "
          f"{len(cases) - ok - errors} outside, {errors} not compared")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", type=Path, help="a folder of FMI 2.0 FMUs (*.fmu)")
    parser.add_argument("--rtol", type=float, default=1e-8,
                        help="CVode's relative tolerance for Model Exchange (default 1e-8)")
    parser.add_argument("--cs-tolerance", type=float, default=1e-12,
                        help="largest difference allowed for co-simulation (default 1e-12)")
    parser.add_argument("--me-factor", type=float, default=100.0,
                        help="Model Exchange bound: this x rtol x max(1, max|value|) "
                             "(default 100)")
    parser.add_argument("--me-max-step", choices=["fmpy", "step"], default="fmpy",
                        help="the master's largest CVode step for Model Exchange: fmpy's, "
                             "(stop - start) / 50 (default), or the master's own default, the "
                             "communication step")
    parser.add_argument("--ref-rtol", type=float, default=1e-12,
                        help="CVode's relative tolerance of the Model Exchange reference run "
                             "(fmpy; default 1e-12)")
    parser.add_argument("--start-time", type=float, help="instead of each FMU's default")
    parser.add_argument("--stop-time", type=float, help="instead of each FMU's default")
    parser.add_argument("--step-size", type=float, help="instead of each FMU's default")
    parser.add_argument("--ssp-dir", type=Path, help="keep the SSPs written there (default: "
                        "a temporary folder)")
    args = parser.parse_args(argv)
    for key in ("rtol", "cs_tolerance", "me_factor", "ref_rtol", "step_size"):
        value = getattr(args, key)
        if value is not None and not value > 0:
            parser.error(f"--{key.replace('_', '-')} must be positive")
    fmus = sorted(args.folder.glob("*.fmu")) if args.folder.is_dir() else []
    if not fmus:
        parser.error(f"{args.folder}: no folder with *.fmu files")
    sys.path.insert(0, str(ROOT))  # this checkout's master
    import fmpy
    import master
    from fmpy import read_model_description

    work = args.ssp_dir.resolve() if args.ssp_dir else Path(tempfile.mkdtemp(prefix="refmus-"))
    print(f"master from {Path(master.__file__).parent}, fmpy {fmpy.__version__}; {args.folder}; "
          f"Model Exchange: CVode rtol {args.rtol:g}, the master's largest step "
          + ("fmpy's, (stop - start) / 50" if args.me_max_step == "fmpy" else
             "its default, the communication step"))
    cases = []
    try:
        for fmu in fmus:
            try:
                md = read_model_description(str(fmu))
            except Exception as e:  # noqa: BLE001 - reported in the table
                print(f"{fmu.name}: not read: {e}")
                continue
            if md.fmiVersion != "2.0":
                print(f"{fmu.name}: FMI {md.fmiVersion}, not compared (FMI 2.0 only)")
                continue
            for interface, present in (("CoSimulation", md.coSimulation),
                                       ("ModelExchange", md.modelExchange)):
                if present is not None:
                    cases.append(run_case(fmu, md, interface, work, args))
        report(cases, args.ref_rtol)
    finally:
        if not args.ssp_dir:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
