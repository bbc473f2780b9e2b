"""What an earlier run left in an output folder, removed once a new run replaces it.

``auvtrack run`` and ``auvtrack.simulate(out=)`` write a run's results and then, beside
them, run.json, summary.json, the paper's figures and report.html. A new run into the same
folder replaces the results as its recorder starts; what the earlier run wrote beside them
must then go, or a report, figures or a summary of another run would pass for the new one's
(a ``--no-report`` rerun, a run of another system, a rerun that failed)."""
from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path


def _identity(path: Path):
    """(inode, mtime, size) of ``path``, None if it is not there."""
    try:
        st = path.stat()
    except OSError:
        return None
    return (st.st_ino, st.st_mtime_ns, st.st_size)


@contextmanager
def replacing_earlier_run(out: Path):
    """Around a run into ``out``: when it leaves (finished, failed or interrupted) and its
    results have replaced the earlier run's, remove the earlier run's records, figures and
    report it has not rewritten. A run that failed before it touched the results leaves
    the folder as it was."""
    from auvtrack.plots import PAPER_FIGURES
    from master.output.results import results_file

    out = Path(out)
    results = results_file(out)
    before = results and _identity(results)
    names = ("run.json", "summary.json", "report.html", *PAPER_FIGURES)
    products = {p: i for p in (out / n for n in names) if (i := _identity(p)) is not None}
    try:
        yield
    finally:
        if products and (results is None or _identity(results) != before):
            for path, was in products.items():
                if _identity(path) == was:
                    path.unlink(missing_ok=True)
