"""`auvtrack run` of the paper `.ssp` stopped by a signal at any moment (issue 24): per
signal and moment, the exit status, what the run printed on stderr, and whether it left a
temporary file or a process behind.

    python benchmarks/signal_moments.py [--ssp PAPER.ssp] [--signals TERM,INT]
                                        [--moments 16] [--first 0.2] [--last 8]
                                        [-- EXTRA RUN ARGUMENTS]

Each run is `auvtrack run SSP --out OUT --no-progress` (the whole paper run with its figures
and report, ~11 s on this machine), started in a session of its own with ``TMPDIR`` a fresh
folder; the signal goes to the process (``os.kill``) MOMENT seconds after the start. Left
behind: anything in ``TMPDIR`` (extracted SSP or FMUs), a hidden ``OUT/.results-*`` or
``OUT/.*.tmp`` file, a half-written figure or report, and any process started by the run
(seen while it ran, every 20 ms) still alive 5 s after it ended. Figures only, no assertion
(the moments land at different stages on a busy machine); ``--check`` exits 1 if any run
did not end as issue 24 asks: status 128 + the signal (0 if the run had already finished),
at most one line saying "interrupted by SIG...", nothing left behind. A run the signal ended
itself (shown as e.g. ``143k``: in the interpreter's start, before auvtrack's first line
installed its handlers) must have printed nothing.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parents[1]


def paper_ssp() -> Path:
    """The built paper `.ssp` (`auvtrack build` builds it if needed and names its folder)."""
    out = subprocess.run([sys.executable, "-m", "auvtrack", "build"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    return Path(out.split("built ", 1)[1].split(" and ", 1)[0])


def leftovers(tmp: Path, out: Path) -> list[str]:
    """Files a finished or interrupted run must not leave: temporary ones anywhere."""
    found = [f"TMPDIR/{p.name}" for p in tmp.iterdir()]
    if out.is_dir():
        found += [f"OUT/{p.name}" for p in out.iterdir()
                  if p.name.startswith(".") or p.name.endswith((".tmp", ".part"))]
    return found


def one_run(ssp: Path, sig: signal.Signals, moment: float, extra: list[str]) -> dict:
    with tempfile.TemporaryDirectory(prefix="signal_moments_") as work:
        tmp, out = Path(work, "tmp"), Path(work, "out")
        tmp.mkdir()
        env = dict(os.environ, TMPDIR=str(tmp))
        start = time.monotonic()
        proc = subprocess.Popen([sys.executable, "-m", "auvtrack", "run", str(ssp), "--out",
                                 str(out), "--no-progress", *extra], cwd=work, env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
        seen: dict[int, psutil.Process] = {}
        sent = False
        while proc.poll() is None:
            now = time.monotonic() - start
            try:
                for child in psutil.Process(proc.pid).children(recursive=True):
                    seen.setdefault(child.pid, child)
            except psutil.NoSuchProcess:
                pass
            if not sent and now >= moment:
                os.kill(proc.pid, sig)
                sent = True
            time.sleep(0.02 if sent or moment - now > 0.02 else max(moment - now, 0))
        err = proc.stderr.read()
        proc.wait()
        _, alive = psutil.wait_procs(list(seen.values()), timeout=5)
        for p in alive:  # do not leave them to the next run
            p.kill()
        return {"status": proc.returncode, "stderr": err.strip(), "sent": sent,
                "files": leftovers(tmp, out), "processes": [p.pid for p in alive],
                "kept": sorted(p.name for p in out.iterdir()) if out.is_dir() else []}


def verdict(sig: signal.Signals, r: dict) -> bool:
    lines = r["stderr"].splitlines()
    if r["files"] or r["processes"]:
        return False
    if r["status"] == 0:
        return True  # finished before the signal came (the output then is the summary)
    if r["status"] == -sig:  # ended by the signal itself, before Python ran our first line
        return not lines
    return (r["status"] == 128 + sig and len(lines) <= 1
            and all(line.startswith(f"auvtrack: interrupted by {sig.name}") for line in lines))


def shell_status(status: int) -> str:
    """The status as a shell shows it: 128 + N for a process ended by signal N (marked)."""
    return f"{128 - status}k" if status < 0 else str(status)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, help="default: the built paper .ssp")
    parser.add_argument("--signals", default="TERM,INT")
    parser.add_argument("--moments", type=int, default=16)
    parser.add_argument("--first", type=float, default=0.2)
    parser.add_argument("--last", type=float, default=8.0)
    parser.add_argument("--check", action="store_true")
    parser.add_argument("extra", nargs="*", help="more `auvtrack run` arguments (after --)")
    args = parser.parse_args()
    # the runs start with Python's own SIGINT handling, even when this script was started
    # with SIGINT ignored (a background job of a shell): a run would then keep ignoring it
    signal.signal(signal.SIGINT, signal.default_int_handler)
    ssp = args.ssp or paper_ssp()
    step = (args.last - args.first) / max(args.moments - 1, 1)
    moments = [round(args.first + k * step, 2) for k in range(args.moments)]
    bad = 0
    for name in args.signals.split(","):
        sig = signal.Signals["SIG" + name.strip().upper().removeprefix("SIG")]
        print(f"{sig.name} ({ssp.name}{' ' + ' '.join(args.extra) if args.extra else ''})")
        print(f"{'at s':>6} {'exit':>4} {'ok':>3}  {'left':<10} message")
        for moment in moments:
            r = one_run(ssp, sig, moment, args.extra)
            ok = verdict(sig, r)
            bad += not ok
            left = ",".join(r["files"] + [f"pid{p}" for p in r["processes"]]) or "-"
            message = r["stderr"].replace("\n", " | ") if r["status"] else "(finished)"
            print(f"{moment:6.2f} {shell_status(r['status']):>4} {'yes' if ok else 'NO':>3}  {left:<10} "
                  f"{message[:300]}", flush=True)
    print(f"{bad} run(s) not as issue 24 asks (exit 143k: ended by the signal itself, before "
          "Python had run auvtrack's first line)")
    return 1 if args.check and bad else 0


if __name__ == "__main__":
    sys.exit(main())
