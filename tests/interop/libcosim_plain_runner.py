"""Run an SSP in OSP libcosim with nothing of ours imported, for a Python that has only
libcosimpy (e.g. a fresh venv of Python 3.12): the host is theirs, the FMUs ours.

    python libcosim_plain_runner.py SSP STEPS OUT.csv Comp.var [Comp.var ...]

Steps the SSD's own algorithm STEPS times and writes ``time`` and each Real variable after
every step (row k at t_k, k = 1..STEPS) to OUT.csv.
"""
import csv
import sys

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver


def main(ssp: str, steps: int, out: str, names: list[str]) -> None:
    ex = CosimExecution.from_ssp_file(ssp)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    refs = {}
    for info in ex.slave_infos():
        for v in ex.slave_variables(info.index):
            refs[f"{info.name.decode()}.{v.name.decode()}"] = (info.index, v.reference)
    where = [refs[name] for name in names]
    with open(out, "w", newline="") as f:
        rows = csv.writer(f)
        rows.writerow(["time", *names])
        for _ in range(steps):
            if not ex.step():
                sys.exit("libcosim: a step failed")
            now = ex.status().current_time * 1e-9
            rows.writerow([repr(now), *(repr(observer.last_real_values(i, [r])[0])
                                        for i, r in where)])


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4:])
