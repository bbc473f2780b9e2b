"""The components closed into the paper's loop, monolithically (150 s)."""

import math

from components.controller import MODE_PURSUE, TrackingController
from components.estimator import TargetEstimator
from components.sonar import Sonar
from components.target import CircularTarget
from components.vehicle import Vehicle


def test_paper_scenario_settles_at_the_desired_distance():
    h = 0.1
    target, sonar = CircularTarget(), Sonar()
    vehicle = Vehicle(x0=270.0, y0=310.0, psi0=math.atan2(10.0, -30.0))
    estimator, controller = TargetEstimator(), TrackingController()
    distances, heading_errors, estimate_errors, modes = [], [], [], set()
    for k in range(1500):
        t = k * h
        tgt = target.state(t)
        o = vehicle.outputs()
        p = (sonar.ping(t, o.x, o.y, o.psi, tgt.x, tgt.y)
             if sonar.due(t, h) else sonar.held)
        estimator.observe(p.count, p.valid, p.range, p.bearing, p.sensor_x,
                          p.sensor_y, p.sensor_psi)
        est = estimator.estimate()
        cmd = controller.update(h, est.x, est.y, est.initialized, o.x, o.y,
                                o.psi, o.r)
        modes.add(cmd.mode)
        vehicle.step(h, cmd.force, cmd.torque)
        estimator.predict(h)
        if t >= 100.0:
            distances.append(math.hypot(tgt.x - o.x, tgt.y - o.y))
            heading_errors.append(abs(cmd.psi_e))
            estimate_errors.append(math.hypot(est.x - tgt.x, est.y - tgt.y))
    assert MODE_PURSUE in modes
    assert 39.0 < min(distances) and max(distances) < 42.0
    assert max(heading_errors) < math.radians(2.0)
    assert max(estimate_errors) < 1.0
