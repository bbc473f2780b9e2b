"""master.session.Session: one load, many runs, each equal to a fresh master.simulate run."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from auvtrack.claims import load_columns
from master import MasterError, simulate
from master.session import Session

RECORD = ["Vehicle.x", "Vehicle.y", "Estimator.x", "Sonar.ping_count", "Sonar.valid"]


@pytest.fixture(scope="module")
def session(paper_ssp):
    s = Session(paper_ssp, record=RECORD)
    yield s
    s.close()


@pytest.fixture(scope="module")
def fresh(paper_ssp, tmp_path_factory):
    """The columns of a fresh simulation: seed 1, 20 s."""
    result = simulate(paper_ssp, tmp_path_factory.mktemp("fresh"), stop_time=20.0,
                      parameters={"Sonar.seed": "1"})
    return load_columns(result.results_path)


def test_runs_after_reset_equal_fresh_simulations(session, fresh):
    first = session.run({"Sonar.seed": 1}, stop_time=20.0)
    other = session.run({"Sonar.seed": 2}, stop_time=30.0)
    again = session.run({"Sonar.seed": 1}, stop_time=20.0)
    columns = fresh
    assert first.rows == again.rows == 201 and other.rows == 301
    for name in ("time", *RECORD):
        assert np.array_equal(first.columns[name], columns[name]), name   # bit for bit
        assert np.array_equal(again.columns[name], columns[name]), name
    assert not np.array_equal(other.columns["Estimator.x"][:201], columns["Estimator.x"])
    assert first.columns["Sonar.valid"].dtype == bool
    assert first.columns["Sonar.ping_count"].dtype == np.int64
    assert first.parameters["Sonar.seed"] == 1 and other.parameters["Sonar.seed"] == 2
    assert session.column_names[0] == "time" and sorted(session.column_names[1:]) == sorted(RECORD)


def test_a_warm_up_is_not_counted_and_changes_no_run(paper_ssp, fresh):
    """warm_up (what a sweep's worker does as it starts): one macro step, not counted; the
    first run after it is the fresh simulation's, bit for bit."""
    with Session(paper_ssp, record=RECORD) as s:
        assert s.warm_up() is True and s.runs == 0
        first = s.run({"Sonar.seed": 1}, stop_time=20.0)
        assert s.runs == 1 and first.rows == 201
        for name in ("time", *RECORD):
            assert np.array_equal(first.columns[name], fresh[name]), name


def test_a_failed_run_leaves_the_session_usable(session):
    with pytest.raises(MasterError, match="sigma_bearing must be >= 0"):
        session.run({"Sonar.sigma_bearing": -1.0}, stop_time=1.0)
    # the next failure is described by its own message, not by the earlier run's
    with pytest.raises(MasterError) as e:
        session.run({"Sonar.sigma_range": -1.0}, stop_time=1.0)
    assert "sigma_range" in str(e.value) and "sigma_bearing" not in str(e.value)
    assert session.usable
    ok = session.run({"Sonar.seed": 1}, stop_time=1.0)
    assert ok.rows == 11


def test_input_errors_before_any_fmu_call(session):
    with pytest.raises(MasterError, match="no variable 'nope'"):
        session.run({"Sonar.nope": 1}, stop_time=1.0)
    with pytest.raises(MasterError, match="not a whole number of steps"):
        session.run(stop_time=1.05, step_size=0.1)
    assert session.run(stop_time=0.5).rows == 6


def test_close_frees_everything(paper_ssp):
    s = Session(paper_ssp)
    work = Path(s._tmp.name)
    assert work.is_dir()
    s.run(stop_time=0.2, algorithm="gauss-seidel")
    s.close()
    assert not work.exists()
    with pytest.raises(MasterError, match="closed"):
        s.run(stop_time=0.2)
    s.close()  # twice is harmless
