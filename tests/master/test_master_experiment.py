"""The fixed-step time grid."""
import pytest

from master import MasterError
from master.run.experiment import resolve_experiment
from master.ssp.ssd import DefaultExperiment


def test_ssd_defaults_and_grid_without_accumulation():
    e = resolve_experiment(DefaultExperiment(0.0, 0.3, 0.1), None, None, None)
    assert (e.start_time, e.stop_time, e.step_size, e.steps) == (0.0, 0.3, 0.1, 3)  # 0.3/0.1 = 2.9999999999999996
    # whole nanoseconds, as libcosim: 3 * 100000000 ns / 1e9 is the double nearest 0.3
    assert [e.time(k) for k in range(4)] == [0.0, 0.1, 0.2, 0.3]
    assert (e.start_ns, e.step_ns) == (0, 100_000_000)


def test_arguments_win_and_start_defaults_to_zero():
    e = resolve_experiment(DefaultExperiment(None, 5.0, 0.5), None, 1440.0, 0.1)
    assert (e.start_time, e.stop_time, e.step_size, e.steps) == (0.0, 1440.0, 0.1, 14400)


@pytest.mark.parametrize("start, stop, h, match", [
    (0.0, 1.0, float("inf"), r"^step size must be finite \(got inf\)$"),
    (0.0, float("inf"), 0.1, r"^stop time must be finite"),
    (0.0, 1.0, "x", r"^step size must be a number \(got 'x'\)$"),
    (0.0, 0.0, 0.1, r"^stop time must be greater than start time"),
    (0.0, 0.05, 0.1, r"not a whole number of steps"),
    (0.0, 1.0 + 1e-6, 0.1, r"not a whole number of steps"),
])
def test_bad_grids(start, stop, h, match):
    with pytest.raises(MasterError, match=match):
        resolve_experiment(DefaultExperiment(), start, stop, h)
