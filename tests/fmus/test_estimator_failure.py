"""The Estimator FMU's slave, in this process: a filter that fails (a covariance that is not
positive definite) is an fmi2Error naming numpy's error, with no warning printed."""
import warnings

import numpy as np

from fmus.auvtrack_estimator import Estimator


def test_a_failing_filter_is_an_error_of_the_step_and_warns_nothing():
    slave = Estimator(instance_name="estimator")
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    assert slave.do_step(0.0, 0.1)
    model = slave.model
    model.observe(1, True, 20.0, 0.3, 0.0, 0.0, 0.0)
    state = model.get_state()
    state["P"] = (-np.eye(4)).tolist()
    model.set_state(state)
    with warnings.catch_warnings(record=True) as issued:
        warnings.simplefilter("always")
        assert slave.do_step(0.1, 0.1) is False
    assert [str(w.message) for w in issued] == []
    assert slave._error == "doStep: Matrix is not positive definite"
    assert slave.do_step(0.2, 0.1) is False                # refused: in the error state
