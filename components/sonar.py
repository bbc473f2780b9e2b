"""Forward-looking sonar: noisy range and body-frame bearing of the target.

For a sensor at (sx, sy) [m] with heading spsi [rad] and a target at (tx, ty):

    rho  = hypot(tx - sx, ty - sy)                       true range [m]
    beta = wrap(atan2(ty - sy, tx - sx) - spsi)          true bearing [rad]
    range   = max(0, rho + sigma_range n1)               measured [m]
    bearing = wrap(beta + sigma_bearing n2)              measured [rad]

with n1, n2 independent standard normals from ``numpy.random.Generator(
PCG64(seed))``.  A ping is valid when rho <= max_range; an invalid ping still
consumes its noise and increments the counter, but reports the last valid
range, bearing and sensor pose (zeros before any) with valid = False.

Pings are scheduled on the grid start_time + k sample_period [s].  At most one
ping is taken per ``ping`` call, so when sample_period is shorter than the
caller's step the effective rate is one ping per step.
"""

import copy
import math
from typing import NamedTuple

import numpy as np

from components import validation
from components.angles import wrap_angle


class Ping(NamedTuple):
    """One sonar return and the sensor pose it was taken from.

    time [s], range [m], bearing [rad] (body frame, (-pi, pi]), valid,
    count (pings taken since reset), sensor_x, sensor_y [m], sensor_psi [rad].
    """
    time: float
    range: float
    bearing: float
    valid: bool
    count: int
    sensor_x: float
    sensor_y: float
    sensor_psi: float


def _time_tolerance(t):
    # Absolute tolerance [s] for comparing times that carry round-off.
    return 1e-9 * max(1.0, abs(t))


def _plain(obj):
    # Deep copy of a bit-generator state with numpy scalars made Python ones.
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    return copy.deepcopy(obj)


def _ping_to_list(p):
    return [float(p.time), float(p.range), float(p.bearing), bool(p.valid),
            int(p.count), float(p.sensor_x), float(p.sensor_y),
            float(p.sensor_psi)]


def _ping_from_list(values):
    t, rng, brg, valid, count, sx, sy, spsi = values
    return Ping(float(t), float(rng), float(brg), bool(valid), int(count),
                float(sx), float(sy), float(spsi))


class Sonar:
    """Range/bearing sonar with pre-drawn noise and a fixed ping schedule."""

    def __init__(self, sigma_range=0.5, sigma_bearing=math.radians(1.0),
                 max_range=60.0, sample_period=0.1, seed=1):
        self.sigma_range = validation.non_negative("sigma_range", sigma_range)
        self.sigma_bearing = validation.non_negative("sigma_bearing",
                                                     sigma_bearing)
        self.max_range = validation.positive("max_range", max_range)
        self.sample_period = validation.positive("sample_period", sample_period)
        self.seed = validation.non_negative_int("seed", seed)
        self.reset()

    def reset(self, start_time=0.0):
        """Reseed, clear the counter and schedule the first ping at start_time [s]."""
        start_time = validation.real("start_time", start_time)
        self._rng = np.random.Generator(np.random.PCG64(self.seed))
        self._start_time = start_time
        self._next_time = start_time
        self._count = 0
        self._held = Ping(start_time, 0.0, 0.0, False, 0, 0.0, 0.0, 0.0)
        self._last_valid = (0.0, 0.0, 0.0, 0.0, 0.0)  # range, bearing, pose
        self._draw_noise()

    def _draw_noise(self):
        self._noise = tuple(self._rng.standard_normal(2).tolist())

    @property
    def held(self):
        """The last ping taken (the reset placeholder before any)."""
        return self._held

    @property
    def next_ping_time(self):
        """Time [s] of the next scheduled ping."""
        return self._next_time

    def due(self, t, h):
        """True when the next ping falls in [t, t + h) (round-off tolerant)."""
        return self._next_time < t + h - _time_tolerance(t)

    def preview(self, t, auv_x, auv_y, auv_psi, target_x, target_y):
        """The ping a ``ping`` at t would return; changes nothing."""
        n1, n2 = self._noise
        dx = target_x - auv_x
        dy = target_y - auv_y
        rho = math.hypot(dx, dy)
        count = self._count + 1
        if rho <= self.max_range:
            beta = wrap_angle(math.atan2(dy, dx) - auv_psi)
            return Ping(t, max(0.0, rho + self.sigma_range * n1),
                        wrap_angle(beta + self.sigma_bearing * n2), True, count,
                        auv_x, auv_y, auv_psi)
        r, b, sx, sy, spsi = self._last_valid
        return Ping(t, r, b, False, count, sx, sy, spsi)

    def ping(self, t, auv_x, auv_y, auv_psi, target_x, target_y):
        """Take a ping at t [s]: count it, use and redraw the noise, schedule
        the next ping at the first grid time strictly after t, hold it."""
        p = self.preview(t, auv_x, auv_y, auv_psi, target_x, target_y)
        self._count = p.count
        self._draw_noise()
        if p.valid:
            self._last_valid = (p.range, p.bearing, p.sensor_x, p.sensor_y,
                                p.sensor_psi)
        k = math.floor((t - self._start_time + _time_tolerance(t))
                       / self.sample_period) + 1
        self._next_time = self._start_time + k * self.sample_period
        self._held = p
        return p

    def get_state(self):
        """JSON-serialisable state, including the RNG and the pending noise."""
        return {
            "rng": _plain(self._rng.bit_generator.state),
            "noise": list(self._noise),
            "start_time": self._start_time,
            "next_time": self._next_time,
            "count": self._count,
            "held": _ping_to_list(self._held),
            "last_valid": list(self._last_valid),
        }

    def set_state(self, state):
        """Restore a state from ``get_state``."""
        rng = np.random.Generator(np.random.PCG64(self.seed))
        rng.bit_generator.state = _plain(state["rng"])
        n1, n2 = state["noise"]
        held = _ping_from_list(state["held"])
        last_valid = tuple(float(v) for v in state["last_valid"])
        if len(last_valid) != 5:
            raise ValueError("malformed sonar state: last_valid needs 5 values")
        self._rng = rng
        self._noise = (float(n1), float(n2))
        self._start_time = float(state["start_time"])
        self._next_time = float(state["next_time"])
        self._count = int(state["count"])
        self._held = held
        self._last_valid = last_valid
