"""Per-run metrics of a campaign, computed on the worker from the run's recorded columns.

Tracking metrics (the paper system; the same measurements as ``auvtrack run``'s summary,
``auvtrack.claims``):

| name | what |
|---|---|
| distance_min, distance_max | true AUV-target distance over the whole run [m] |
| settled_distance_min, settled_distance_max | the same for t >= 60 s [m] |
| heading_error_p99_deg, heading_error_max_deg | 99th percentile / maximum of abs(psi_e), t >= 60 s [deg] |
| ukf_rmse, raw_fix_rmse | target position RMSE of the estimate / of the raw sonar fixes, t >= 60 s [m] |
| energy_J | integral of abs(F u) dt: surge force times surge velocity (Vehicle.u), trapezoidal [J] |
| pings | valid sonar pings |
| claims | one column per paper claim, ``claim_<key>``: PASS, FAIL or n/a, and ``claims_passed`` |

Any recorded variable: ``min:Comp.var``, ``max:Comp.var``, ``mean:Comp.var``,
``final:Comp.var`` (column named as written).
"""
from __future__ import annotations

import math

import numpy as np

from auvtrack import claims, scenario

TRACKING = ("distance_min", "distance_max", "settled_distance_min", "settled_distance_max",
            "heading_error_p99_deg", "heading_error_max_deg", "ukf_rmse", "raw_fix_rmse",
            "energy_J", "pings", "claims")
STATS = ("min", "max", "mean", "final")
# the paper claims of auvtrack.claims.evaluate, in its order
CLAIM_KEYS = ("min_distance", "sonar_range", "distance_band", "heading_error", "coast_force",
              "ukf_filters")
DEFAULT_PLOTS = ("distance_min", "distance_max", "heading_error_p99_deg", "ukf_rmse", "energy_J")
ENERGY_VARIABLES = ("Controller.F", "Vehicle.u")


class MetricError(Exception):
    pass


def check(names: list[str]) -> None:
    for n in names:
        stat, sep, var = n.partition(":")
        if sep:
            if stat not in STATS or "." not in var:
                raise MetricError(f"metric {n!r}: expected one of {', '.join(STATS)} followed by "
                                  ":Component.variable")
        elif n not in TRACKING:
            raise MetricError(f"unknown metric {n!r} (known: {', '.join(TRACKING)}, or "
                              f"{'/'.join(STATS)}:Component.variable)")


def needs_tracking(names: list[str]) -> bool:
    return any(":" not in n for n in names)


def recorded_variables(names: list[str]) -> list[str]:
    """The variables a run must record for these metrics."""
    wanted = list(claims.REQUIRED) + list(ENERGY_VARIABLES) if needs_tracking(names) else []
    for n in names:
        stat, sep, var = n.partition(":")
        if sep and var not in wanted:
            wanted.append(var)
    return wanted


def columns_of(names: list[str]) -> list[str]:
    """The table columns these metrics produce, in order."""
    out = []
    for n in names:
        if n == "claims":
            out += [f"claim_{k}" for k in CLAIM_KEYS] + ["claims_passed"]
        else:
            out.append(n)
    return out


def compute(names: list[str], columns: dict[str, np.ndarray], parameters: dict) -> dict:
    """Metric column -> value (floats, ints; claims as 'PASS' / 'FAIL' / 'n/a')."""
    c = {k: np.asarray(v, dtype=float) for k, v in columns.items() if v.dtype != object}
    out: dict[str, object] = {}
    summary = None
    if needs_tracking(names):
        summary = claims.evaluate(c, claims.Limits.from_parameters(parameters))
    t = c["time"]
    settled = t >= t[0] + scenario.SETTLING_TIME
    for n in names:
        stat, sep, var = n.partition(":")
        if sep:
            x = c[var]
            out[n] = float({"min": np.min, "max": np.max, "mean": np.mean,
                            "final": lambda a: a[-1]}[stat](x))
        elif n == "claims":
            verdicts = [cl.passed for cl in summary.claims]
            for key, v in zip(CLAIM_KEYS, verdicts):
                out[f"claim_{key}"] = {True: "PASS", False: "FAIL", None: "n/a"}[v]
            out["claims_passed"] = summary.all_passed
        elif n == "heading_error_p99_deg":
            psi_e = np.abs(c["Controller.psi_e"][settled])
            out[n] = math.degrees(float(np.percentile(psi_e, 99))) if psi_e.size else math.nan
        elif n == "heading_error_max_deg":
            out[n] = summary.settled_heading_error_max_deg
        elif n == "energy_J":
            power = np.abs(c["Controller.F"] * c["Vehicle.u"])
            out[n] = float(np.sum((power[1:] + power[:-1]) * np.diff(t)) / 2.0)
        elif n == "pings":
            out[n] = summary.pings
        else:
            out[n] = float(getattr(summary, n))
    return out
