import json
import math

import pytest

from components.controller import (MODE_COAST, MODE_HOLD, MODE_PURSUE, PID,
                                   Command, TrackingController)


# ---- PID -------------------------------------------------------------------

def test_pid_output_is_pure_and_clamped():
    pid = PID(2.0, 0.5, 1.0, -10.0, 10.0)
    pid.integral = 4.0
    assert pid.output(1.0, 3.0) == 2.0 + 2.0 + 3.0
    assert pid.output(100.0, 0.0) == 10.0
    assert pid.output(-100.0, 0.0) == -10.0
    assert pid.integral == 4.0


def test_pid_advance_integrates_then_outputs():
    pid = PID(2.0, 0.5, 1.0, -10.0, 10.0)
    assert pid.advance(1.0, 3.0, 0.1) == pytest.approx(2.0 + 0.5 * 0.1 + 3.0)
    assert pid.integral == pytest.approx(0.1)


def test_pid_anti_windup():
    pid = PID(0.1, 1.0, 0.0, -1.0, 1.0)
    history = []
    for _ in range(200):
        u = pid.advance(1.0, 0.0, 0.1)
        history.append(pid.integral)
    assert u == 1.0
    # Integration stops once kp e + ki I exceeds the limit: I <= 0.9 + e dt.
    assert max(history) <= 1.0 + 1e-12
    assert history[-1] == history[-50]
    # An error of the other sign unwinds at once, even while saturated.
    pid.advance(-0.05, 0.0, 0.1)
    assert pid.integral == pytest.approx(history[-1] - 0.005)
    # Saturated low with a negative error: frozen too.
    low = PID(1.0, 1.0, 0.0, -1.0, 1.0)
    low.advance(-5.0, 0.0, 0.1)
    assert low.integral == 0.0


def test_pid_state_round_trip_and_reset():
    pid = PID(1.0, 1.0, 0.0, -5.0, 5.0)
    pid.advance(0.7, 0.0, 0.1)
    saved = json.loads(json.dumps(pid.get_state()))
    a = [pid.advance(0.3, 0.0, 0.1) for _ in range(5)]
    pid.set_state(saved)
    assert [pid.advance(0.3, 0.0, 0.1) for _ in range(5)] == a
    pid.reset()
    assert pid.integral == 0.0


@pytest.mark.parametrize("args, message", [
    ((-1.0, 0.0, 0.0, -1.0, 1.0), r"kp must be >= 0 \(got -1.0\)"),
    ((1.0, math.nan, 0.0, -1.0, 1.0), "ki must be finite"),
    ((1.0, 0.0, 0.0, 1.0, 1.0), r"output_max must be > output_min = 1.0 \(got 1.0\)"),
])
def test_pid_rejects_bad_parameters(args, message):
    with pytest.raises(ValueError, match=message):
        PID(*args)


# ---- TrackingController ----------------------------------------------------

def test_hand_computed_commands():
    c = TrackingController(surge_kd=2.0)
    # AUV at the origin heading -0.1 rad, turning at 0.02 rad/s; target 45 m east.
    pure = c.command(45.0, 0.0, True, 0.0, 0.0, -0.1, 0.02)
    assert pure == pytest.approx(Command(300.0, 36.0, 45.0, 0.0, 0.1, MODE_PURSUE))
    assert pure.mode == MODE_PURSUE
    # T = 400 * 0.1 - 200 * 0.02 = 36; e = 5: I = 0.5, F = 60*5 + 0.5*0.5 = 300.25.
    first = c.update(0.1, 45.0, 0.0, True, 0.0, 0.0, -0.1, 0.02)
    assert first == pytest.approx(Command(300.25, 36.0, 45.0, 0.0, 0.1, MODE_PURSUE))
    assert c.surge.integral == pytest.approx(0.5)
    # e = 6, de/dt = 10: F = 360 + 0.5 * (0.5 + 0.6) + 2 * 10 = 380.55.
    second = c.update(0.1, 46.0, 0.0, True, 0.0, 0.0, -0.1, 0.02)
    assert second.force == pytest.approx(380.55)


def test_command_does_not_change_state():
    c = TrackingController(heading_ki=1.0)
    c.update(0.1, 60.0, 10.0, True, 0.0, 0.0, 0.0, 0.0)
    before = c.get_state()
    c.command(70.0, -30.0, True, 0.0, 0.0, 0.0, 0.1)
    assert c.get_state() == before


def test_sign_convention_target_to_the_left_gives_positive_torque():
    c = TrackingController()
    left = c.command(10.0, 10.0, True, 0.0, 0.0, 0.0, 0.0)
    right = c.command(10.0, -10.0, True, 0.0, 0.0, 0.0, 0.0)
    assert left.psi_e > 0 and left.torque > 0
    assert right.psi_e < 0 and right.torque < 0
    # Yaw rate towards the target damps the torque (derivative on -r).
    assert c.command(10.0, 1.0, True, 0.0, 0.0, 0.0, 0.1).torque < \
        c.command(10.0, 1.0, True, 0.0, 0.0, 0.0, 0.0).torque


def test_no_force_within_desired_distance():
    c = TrackingController()
    for _ in range(20):
        c.update(0.1, 45.0, 0.0, True, 0.0, 0.0, 0.0, 0.0)
    assert c.surge.integral > 0
    for d in (40.0, 39.99, 30.0, 20.0, 10.0, 0.0):
        cmd = c.update(0.1, d, 0.0, True, 0.0, 0.0, 0.0, 0.0)
        assert cmd.force == 0.0 and cmd.mode == MODE_COAST
        assert c.surge.integral == 0.0
        assert c.command(d, 0.0, True, 0.0, 0.0, 0.0, 0.0).force == 0.0
    assert c.update(0.1, 40.01, 0.0, True, 0.0, 0.0, 0.0, 0.0).mode == MODE_PURSUE


def test_saturation_and_anti_windup():
    c = TrackingController()
    for _ in range(50):
        cmd = c.update(0.1, 0.0, 200.0, True, 0.0, 0.0, math.pi, 0.0)
    assert cmd.force == 500.0              # 60 * 160 >> 500
    assert abs(cmd.torque) == 200.0        # 400 * pi/2 >> 200
    assert c.surge.integral == 0.0         # never integrated while saturated
    assert c.heading.integral == 0.0


def test_hold_mode_outputs_zeros_and_freezes_state():
    c = TrackingController(heading_ki=1.0)
    c.update(0.1, 50.0, 5.0, True, 0.0, 0.0, 0.0, 0.0)
    before = c.get_state()
    cmd = c.update(0.1, 50.0, 5.0, False, 0.0, 0.0, 0.0, 0.3)
    assert cmd == Command(0.0, 0.0, 0.0, 0.0, 0.0, MODE_HOLD)
    assert c.command(50.0, 5.0, False, 0.0, 0.0, 0.0, 0.3) == cmd
    after = c.get_state()
    assert after["heading"] == before["heading"] and after["surge"] == before["surge"]


def test_controller_state_round_trip_and_reset():
    c = TrackingController(heading_ki=2.0, surge_kd=3.0)
    inputs = [(50.0 + k, 10.0 - k, True, 0.0, 0.0, 0.1 * k, 0.01) for k in range(10)]
    for i in inputs[:3]:
        c.update(0.1, *i)
    saved = json.loads(json.dumps(c.get_state()))
    a = [c.update(0.1, *i) for i in inputs[3:]]
    c.set_state(saved)
    assert [c.update(0.1, *i) for i in inputs[3:]] == a
    c.reset()
    assert c.heading.integral == c.surge.integral == 0.0


@pytest.mark.parametrize("kwargs, message", [
    ({"limit_distance": 0.0}, r"limit_distance must be > 0 \(got 0.0\)"),
    ({"desired_distance": 20.0}, "desired_distance must be > limit_distance"),
    ({"sonar_range": 40.0}, "sonar_range must be > desired_distance"),
    ({"torque_max": -1.0}, "torque_max must be > 0"),
    ({"force_max": math.inf}, "force_max must be finite"),
    ({"heading_kd": -200.0}, r"heading_kd must be >= 0 \(got -200.0\)"),
    ({"surge_ki": math.nan}, "surge_ki must be finite"),
])
def test_controller_rejects_bad_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TrackingController(**kwargs)


@pytest.mark.parametrize("dt", [0.0, -1.0, math.nan])
def test_update_rejects_bad_dt(dt):
    with pytest.raises(ValueError, match="dt must be > 0"):
        TrackingController().update(dt, 50.0, 0.0, True, 0.0, 0.0, 0.0, 0.0)
