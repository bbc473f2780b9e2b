"""The interface contract: the inputs and outputs each role's FMU must have.

This is the single source for the FMI interface of the five roles. Our adapters declare
their inputs and outputs from it, the SSD's connectors are checked against it
(tests/fmus/test_contract.py), and docs/interface.md is generated from it
(``python -m fmus.contract``). Another vendor's FMU can replace one of ours when it has
these variables with these names, types, causalities and units.

Units are SI with radians; frames follow the paper: inertial (x, y) on the horizontal
plane, heading psi measured from the x axis, body frame (surge u along the bow, sway v).
"""
from __future__ import annotations

from dataclasses import dataclass, field

REAL, INTEGER, BOOLEAN = "Real", "Integer", "Boolean"


@dataclass(frozen=True)
class Variable:
    """One FMI scalar variable: name, type, causality, SI unit ('' = none) and meaning."""

    name: str
    type: str
    causality: str
    unit: str = ""
    description: str = ""
    start: float | int | bool | None = None
    tunable: bool = False

    @property
    def default(self) -> float | int | bool:
        """The start value, or the type's zero for a variable without one."""
        if self.start is not None:
            return self.start
        return {REAL: 0.0, INTEGER: 0, BOOLEAN: False}[self.type]


def inp(name: str, unit: str, description: str, type: str = REAL) -> Variable:
    """An input; starts at the type's zero until the master sets it."""
    return Variable(name, type, "input", unit if type == REAL else "", description,
                    start={REAL: 0.0, INTEGER: 0, BOOLEAN: False}[type])


def out(name: str, unit: str, description: str, type: str = REAL) -> Variable:
    """An output, computed by the FMU (valid by the end of initialization)."""
    return Variable(name, type, "output", unit if type == REAL else "", description)


def par(name: str, unit: str, description: str, start, type: str = REAL,
        tunable: bool = False) -> Variable:
    """A parameter with its default value."""
    return Variable(name, type, "parameter", unit if type == REAL else "", description,
                    start=start, tunable=tunable)


@dataclass(frozen=True)
class Role:
    """A role's interface. ``init_feedthrough``: outputs depend on inputs during
    initialization (they never do within a step: all our outputs change only in doStep)."""

    name: str
    instance: str
    summary: str
    inputs: tuple[Variable, ...] = ()
    outputs: tuple[Variable, ...] = ()
    init_feedthrough: bool = False
    variables: dict[str, Variable] = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "variables", {v.name: v for v in self.inputs + self.outputs})


TARGET = Role(
    "target", "Target", "Target motion: a circle, eq. (21) of the paper.",
    outputs=(
        out("x", "m", "target position, inertial x"),
        out("y", "m", "target position, inertial y"),
        out("vx", "m/s", "target velocity, inertial x"),
        out("vy", "m/s", "target velocity, inertial y"),
        out("heading", "rad", "direction of the target's velocity, atan2(vy, vx)"),
        out("speed", "m/s", "target speed over ground"),
    ),
)

VEHICLE = Role(
    "vehicle", "Vehicle",
    "INFANTE AUV, 3-DOF horizontal-plane dynamics in a constant current, eqs. (1)-(8).",
    inputs=(
        inp("F", "N", "surge force applied to the AUV"),
        inp("T", "N.m", "yaw torque applied to the AUV"),
    ),
    outputs=(
        out("x", "m", "AUV position, inertial x"),
        out("y", "m", "AUV position, inertial y"),
        out("psi", "rad", "AUV heading (continuous, not wrapped)"),
        out("u", "m/s", "surge velocity over ground (u_r + u_c)"),
        out("v", "m/s", "sway velocity over ground (v_r + v_c)"),
        out("r", "rad/s", "yaw rate"),
        out("u_r", "m/s", "surge velocity relative to the water"),
        out("v_r", "m/s", "sway velocity relative to the water"),
    ),
)

SONAR = Role(
    "sonar", "Sonar",
    "Range/bearing sonar with Gaussian noise, gated at its range, sampled periodically; "
    "each ping carries the sensor pose and time it was taken at.",
    inputs=(
        inp("auv_x", "m", "sensor (AUV) position, inertial x"),
        inp("auv_y", "m", "sensor (AUV) position, inertial y"),
        inp("auv_psi", "rad", "sensor (AUV) heading"),
        inp("target_x", "m", "true target position, inertial x"),
        inp("target_y", "m", "true target position, inertial y"),
    ),
    outputs=(
        out("range", "m", "measured range of the last ping (last valid value when invalid)"),
        out("bearing", "rad", "measured bearing of the last ping, body frame, in (-pi, pi]"),
        out("valid", "", "the last ping saw the target (true range <= max_range)", BOOLEAN),
        out("ping_count", "", "number of pings so far; changes exactly when a new ping is out",
            INTEGER),
        out("ping_time", "s", "time the last ping was taken at"),
        out("sensor_x", "m", "sensor position at the last ping, inertial x"),
        out("sensor_y", "m", "sensor position at the last ping, inertial y"),
        out("sensor_psi", "rad", "sensor heading at the last ping"),
    ),
    init_feedthrough=True,
)

ESTIMATOR = Role(
    "estimator", "Estimator",
    "Target state estimator (UKF, constant-velocity model) from range/bearing pings.",
    inputs=(
        inp("range", "m", "measured range"),
        inp("bearing", "rad", "measured bearing, body frame"),
        inp("valid", "", "the ping saw the target", BOOLEAN),
        inp("ping_count", "", "ping counter; a new value means a new ping", INTEGER),
        inp("sensor_x", "m", "sensor position at the ping, inertial x"),
        inp("sensor_y", "m", "sensor position at the ping, inertial y"),
        inp("sensor_psi", "rad", "sensor heading at the ping"),
    ),
    outputs=(
        out("x", "m", "estimated target position, inertial x"),
        out("y", "m", "estimated target position, inertial y"),
        out("vx", "m/s", "estimated target velocity, inertial x"),
        out("vy", "m/s", "estimated target velocity, inertial y"),
        out("std_x", "m", "standard deviation of the x estimate"),
        out("std_y", "m", "standard deviation of the y estimate"),
        out("initialized", "", "an estimate exists (a valid ping was received)", BOOLEAN),
    ),
    init_feedthrough=True,
)

CONTROLLER = Role(
    "controller", "Controller",
    "Pure-pursuit guidance, PID heading and surge control and the tracking strategy.",
    inputs=(
        inp("target_x", "m", "estimated target position, inertial x"),
        inp("target_y", "m", "estimated target position, inertial y"),
        inp("target_valid", "", "the target estimate is valid", BOOLEAN),
        inp("x", "m", "AUV position, inertial x"),
        inp("y", "m", "AUV position, inertial y"),
        inp("psi", "rad", "AUV heading"),
        inp("r", "rad/s", "AUV yaw rate"),
    ),
    outputs=(
        out("F", "N", "surge force command"),
        out("T", "N.m", "yaw torque command"),
        out("distance", "m", "Z_e: distance from the AUV to the estimated target"),
        out("psi_d", "rad", "desired heading (pure pursuit), in (-pi, pi]"),
        out("psi_e", "rad", "heading error psi_d - psi, in (-pi, pi]"),
        out("mode", "", "0 hold (no estimate), 1 coast (Z_e <= l_d, F = 0), 2 pursue",
            INTEGER),
    ),
    init_feedthrough=True,
)

ROLES: dict[str, Role] = {r.name: r for r in (TARGET, VEHICLE, SONAR, ESTIMATOR, CONTROLLER)}


def markdown() -> str:
    """The contract as the Markdown tables of docs/interface.md."""
    lines = ["# Interface contract", "",
             "Generated from `fmus/contract.py` by `python -m fmus.contract`; do not edit.", ""]
    for role in ROLES.values():
        lines += [f"## {role.instance} (role `{role.name}`)", "", role.summary, "",
                  "| variable | causality | type | unit | meaning |",
                  "|---|---|---|---|---|"]
        for v in role.inputs + role.outputs:
            lines.append(f"| `{v.name}` | {v.causality} | {v.type} | {v.unit or '-'} "
                         f"| {v.description} |")
        feed = "depend" if role.init_feedthrough else "do not depend"
        lines += ["", f"Outputs {feed} on inputs during initialization; within a step no "
                  "output depends on an input (no direct feedthrough).", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown(), end="")
