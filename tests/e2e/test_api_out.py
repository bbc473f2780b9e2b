"""``auvtrack.simulate(out=)`` into the folder of an earlier run leaves only its own files
beside its results, as ``auvtrack run`` does (auvtrack/earlier_run.py): the earlier run's
summary.json stayed beside the new results before."""
from __future__ import annotations

import auvtrack


def test_a_rerun_through_the_api_leaves_nothing_of_the_earlier_run(paper_ssp, tmp_path):
    out = tmp_path / "out"
    auvtrack.simulate(ssp=paper_ssp, stop_time=2, out=out)
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "run.json", "summary.json"]
    auvtrack.simulate(ssp=paper_ssp, stop_time=1, out=out, record=["Vehicle.*"])
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "run.json"]
