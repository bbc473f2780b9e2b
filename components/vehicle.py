"""INFANTE AUV 3-DOF horizontal-plane model with a constant current.

State (x, y, psi, u_r, v_r, r): inertial position [m], heading [rad] and the
body-frame velocities relative to the water: surge u_r, sway v_r [m/s], yaw
rate r [rad/s].  Inputs: surge force F [N] and yaw torque T [N m].
Eqs. (1)-(8) of the paper, with the typos fixed as in DESIGN.md:

    u_r' = (m22/m11) v_r r - (X_u/m11) u_r - (X_uu/m11) u_r|u_r| + F/m11
    v_r' = -(m11/m22) u_r r - (Y_v/m22) v_r - (Y_vv/m22) v_r|v_r|
    r'   = ((m11-m22)/m33) u_r v_r - (N_r/m33) r - (N_rr/m33) r|r| + T/m33
    x'   = (u_c + u_r) cos psi - (v_c + v_r) sin psi
    y'   = (u_c + u_r) sin psi + (v_c + v_r) cos psi
    psi' = r
    u_c  = U_c cos(psi_c - psi),   v_c = U_c sin(psi_c - psi)

The current terms of x', y' reduce exactly to the constant inertial current
(U_c cos psi_c, U_c sin psi_c); the code uses that form.  The Coriolis terms
conserve the kinetic energy 0.5 (m11 u_r^2 + m22 v_r^2 + m33 r^2) [J].
"""

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

from components import validation

# Relative tolerance for treating h / internal_step as an integer.
_SUBSTEP_TOL = 1e-9
# Refuse steps that would take longer than hours to integrate.
_MAX_SUBSTEPS = 1e9


@dataclass(frozen=True)
class InfanteCoefficients:
    """INFANTE inertia [kg, kg m^2] and damping coefficients (positive).

    m11, m22 [kg], m33 [kg m^2]: rigid body plus added mass, all > 0.
    X_u, Y_v [kg/s], N_r [kg m^2/s]: linear damping, >= 0.
    X_uu, Y_vv [kg/m], N_rr [kg m^2]: quadratic damping, >= 0.
    """
    m11: float = 215.0
    m22: float = 265.0
    m33: float = 80.0
    X_u: float = 70.0
    X_uu: float = 100.0
    Y_v: float = 100.0
    Y_vv: float = 200.0
    N_r: float = 50.0
    N_rr: float = 100.0

    def __post_init__(self):
        for f in fields(self):
            check = (validation.positive if f.name in ("m11", "m22", "m33")
                     else validation.non_negative)
            object.__setattr__(self, f.name, check(f.name, getattr(self, f.name)))


class VehicleOutputs(NamedTuple):
    """Pose x, y [m], psi [rad] (not wrapped); ground velocity u, v [m/s] in
    the body frame; yaw rate r [rad/s]; water-relative u_r, v_r [m/s]."""
    x: float
    y: float
    psi: float
    u: float
    v: float
    r: float
    u_r: float
    v_r: float


def substep_count(h, max_step):
    """Number n = ceil(h / max_step) of equal substeps, so h / n <= max_step.

    A ratio within a relative 1e-9 of an integer is taken as that integer, so
    float round-off (e.g. 1.1 / 0.1 = 11.000000000000002) adds no substep.
    """
    ratio = h / max_step
    if not ratio <= _MAX_SUBSTEPS:
        raise ValueError(f"h / internal_step must be <= {_MAX_SUBSTEPS:g} "
                         f"(got {h!r} / {max_step!r})")
    n = round(ratio)
    if n < 1 or abs(ratio - n) > _SUBSTEP_TOL * ratio:
        n = math.ceil(ratio)
    return n


class Vehicle:
    """INFANTE 3-DOF dynamics integrated with classical RK4.

    ``state`` is the tuple (x, y, psi, u_r, v_r, r).  ``step(h, F, T)``
    holds F and T constant and takes n = ``substep_count(h, internal_step)``
    equal RK4 substeps of h / n [s].
    """

    def __init__(self, coefficients=InfanteCoefficients(), current_speed=0.1,
                 current_direction=math.pi / 4, x0=0.0, y0=0.0, psi0=0.0,
                 u_r0=0.0, v_r0=0.0, r0=0.0, internal_step=0.05):
        if not isinstance(coefficients, InfanteCoefficients):
            raise ValueError("coefficients must be an InfanteCoefficients "
                             f"(got {coefficients!r})")
        self.coefficients = c = coefficients
        self.current_speed = validation.non_negative("current_speed", current_speed)
        self.current_direction = validation.real("current_direction",
                                                 current_direction)
        self.initial_state = (
            validation.real("x0", x0), validation.real("y0", y0),
            validation.real("psi0", psi0), validation.real("u_r0", u_r0),
            validation.real("v_r0", v_r0), validation.real("r0", r0))
        self.internal_step = validation.positive("internal_step", internal_step)
        # Inertial current [m/s] and the coefficient ratios of eqs. (4)-(6).
        self.set_current(self.current_speed, self.current_direction)
        self._k = (c.m22 / c.m11, c.X_u / c.m11, c.X_uu / c.m11, 1.0 / c.m11,
                   c.m11 / c.m22, c.Y_v / c.m22, c.Y_vv / c.m22,
                   (c.m11 - c.m22) / c.m33, c.N_r / c.m33, c.N_rr / c.m33,
                   1.0 / c.m33)
        self.reset()

    def set_current(self, speed, direction):
        """Change the current to ``speed`` [m/s] >= 0 towards ``direction`` [rad] (from now on;
        the state is kept)."""
        self.current_speed = validation.non_negative("current_speed", speed)
        self.current_direction = validation.real("current_direction", direction)
        self._cx = self.current_speed * math.cos(self.current_direction)
        self._cy = self.current_speed * math.sin(self.current_direction)

    def reset(self):
        """Return to the initial conditions."""
        self.state = self.initial_state

    def derivatives(self, state, force, torque):
        """Time derivative of ``state`` (x, y, psi, u_r, v_r, r) under F, T."""
        _, _, psi, u_r, v_r, r = state
        return self._rates(psi, u_r, v_r, r, force, torque)

    def _rates(self, psi, u_r, v_r, r, force, torque):
        # The right-hand side; x and y do not enter it.
        a1, a2, a3, a4, b1, b2, b3, c1, c2, c3, c4 = self._k
        cos_psi = math.cos(psi)
        sin_psi = math.sin(psi)
        return (self._cx + u_r * cos_psi - v_r * sin_psi,
                self._cy + u_r * sin_psi + v_r * cos_psi,
                r,
                a1 * v_r * r - a2 * u_r - a3 * u_r * abs(u_r) + a4 * force,
                -b1 * u_r * r - b2 * v_r - b3 * v_r * abs(v_r),
                c1 * u_r * v_r - c2 * r - c3 * r * abs(r) + c4 * torque)

    def step(self, h, force, torque):
        """Advance the state by ``h`` [s] > 0 with F [N], T [N m] held."""
        validation.time_step("h", h)
        n = substep_count(h, self.internal_step)
        dt = h / n
        half = 0.5 * dt
        sixth = dt / 6.0
        f = self._rates
        x, y, psi, u, v, r = self.state
        for _ in range(n):
            # Classical RK4; the stages only need (psi, u_r, v_r, r).
            a = f(psi, u, v, r, force, torque)
            b = f(psi + half * a[2], u + half * a[3], v + half * a[4],
                  r + half * a[5], force, torque)
            c = f(psi + half * b[2], u + half * b[3], v + half * b[4],
                  r + half * b[5], force, torque)
            d = f(psi + dt * c[2], u + dt * c[3], v + dt * c[4],
                  r + dt * c[5], force, torque)
            x += sixth * (a[0] + 2.0 * (b[0] + c[0]) + d[0])
            y += sixth * (a[1] + 2.0 * (b[1] + c[1]) + d[1])
            psi += sixth * (a[2] + 2.0 * (b[2] + c[2]) + d[2])
            u += sixth * (a[3] + 2.0 * (b[3] + c[3]) + d[3])
            v += sixth * (a[4] + 2.0 * (b[4] + c[4]) + d[4])
            r += sixth * (a[5] + 2.0 * (b[5] + c[5]) + d[5])
        self.state = (x, y, psi, u, v, r)

    def outputs(self):
        """Current ``VehicleOutputs``; u = u_r + u_c, v = v_r + v_c at psi."""
        x, y, psi, u_r, v_r, r = self.state
        rel = self.current_direction - psi
        return VehicleOutputs(x, y, psi,
                              u_r + self.current_speed * math.cos(rel),
                              v_r + self.current_speed * math.sin(rel),
                              r, u_r, v_r)

    @property
    def kinetic_energy(self):
        """0.5 (m11 u_r^2 + m22 v_r^2 + m33 r^2) [J] (water-relative)."""
        c = self.coefficients
        _, _, _, u_r, v_r, r = self.state
        return 0.5 * (c.m11 * u_r * u_r + c.m22 * v_r * v_r + c.m33 * r * r)

    def get_state(self):
        """JSON-serialisable state."""
        return {"state": [float(v) for v in self.state]}

    def set_state(self, state):
        """Restore a state from ``get_state``."""
        values = tuple(float(v) for v in state["state"])
        if len(values) != 6:
            raise ValueError(f"state must have 6 values (got {len(values)})")
        self.state = values
