"""The paper's claims (section V), measured on a results.csv of the tracking system.

Columns used (instance names of the paper SSD): Target.x/y, Vehicle.x/y, Controller.F,
Controller.distance (Z_e, to the estimate), Controller.psi_e, Estimator.x/y, and the Sonar's
range, bearing, valid, ping_count, ping_time, sensor_x/y/psi.

* true distance d(t) = |AUV(t) - target(t)| from the same row (both at time t);
* estimate error: Estimator.(x, y) at row t is the estimate for time t (the paper's UKF,
  or whichever estimator FMU the SSP names);
* raw sonar fix: sensor + range (cos(sensor_psi + bearing), sin(...)) of each valid ping,
  compared with the true target at the ping's own time (ping_time), one sample per ping.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from auvtrack import scenario

REQUIRED = ("Target.x", "Target.y", "Vehicle.x", "Vehicle.y", "Controller.F",
            "Controller.distance", "Controller.psi_e", "Estimator.x", "Estimator.y",
            "Sonar.range", "Sonar.bearing", "Sonar.valid", "Sonar.ping_count",
            "Sonar.ping_time", "Sonar.sensor_x", "Sonar.sensor_y", "Sonar.sensor_psi")


@dataclass(frozen=True)
class Limits:
    """The tracking strategy's distances [m]: l_l, l_d and l_m."""
    limit_distance: float = scenario.LIMIT_DISTANCE
    desired_distance: float = scenario.DESIRED_DISTANCE
    sonar_range: float = scenario.SONAR_RANGE

    @classmethod
    def from_parameters(cls, parameters: dict[str, float]) -> "Limits":
        """The Controller's parameters of a run (``"Controller.limit_distance"`` ...),
        the paper's values where absent."""
        return cls(**{f: float(parameters.get(f"Controller.{f}", getattr(cls, f)))
                      for f in ("limit_distance", "desired_distance", "sonar_range")})


@dataclass
class Claim:
    claim: str
    measured: str
    passed: bool | None          # None: not evaluated (e.g. the run is shorter than 60 s)


@dataclass
class Summary:
    distance_min: float
    distance_max: float
    settled_distance_min: float
    settled_distance_max: float
    settled_heading_error_max_deg: float
    ukf_rmse: float
    raw_fix_rmse: float
    pings: int
    claims: list[Claim] = field(default_factory=list)

    @property
    def all_passed(self) -> bool:
        return all(c.passed is not False for c in self.claims)

    def to_dict(self) -> dict:
        """The fields as JSON takes them: a figure the run does not define (NaN) is None."""
        fields = {k: None if isinstance(v, float) and math.isnan(v) else v
                  for k, v in asdict(self).items()}
        return fields | {"all_passed": self.all_passed}


def load_columns(path: Path) -> dict[str, np.ndarray]:
    """results.csv (or .parquet) as column name -> float array (``master.output.results``)."""
    from master.output.results import read_results
    return read_results(path)


def is_tracking_run(columns: dict[str, np.ndarray]) -> bool:
    return all(name in columns for name in REQUIRED)


def raw_fixes(columns: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ping time [s], x [m], y [m]) of every valid ping's polar fix, once per ping:
    sensor + range (cos(sensor_psi + bearing), sin(sensor_psi + bearing))."""
    c = columns
    valid = c["Sonar.valid"] > 0.5
    _, first = np.unique(c["Sonar.ping_count"][valid], return_index=True)
    rows = np.flatnonzero(valid)[first]
    angle = c["Sonar.sensor_psi"][rows] + c["Sonar.bearing"][rows]
    return (c["Sonar.ping_time"][rows],
            c["Sonar.sensor_x"][rows] + c["Sonar.range"][rows] * np.cos(angle),
            c["Sonar.sensor_y"][rows] + c["Sonar.range"][rows] * np.sin(angle))


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values ** 2))) if values.size else math.nan


def evaluate(columns: dict[str, np.ndarray], limits: Limits = Limits()) -> Summary:
    """Measure the run against the paper's claims."""
    c = columns
    limit_distance, desired_distance, sonar_range = (
        limits.limit_distance, limits.desired_distance, limits.sonar_range)
    t = c["time"]
    d = np.hypot(c["Vehicle.x"] - c["Target.x"], c["Vehicle.y"] - c["Target.y"])
    settled = t >= t[0] + scenario.SETTLING_TIME
    psi_e = np.abs(c["Controller.psi_e"])
    ukf_err = np.hypot(c["Estimator.x"] - c["Target.x"], c["Estimator.y"] - c["Target.y"])

    ping_t, fix_x, fix_y = raw_fixes(c)
    raw_err = np.hypot(fix_x - np.interp(ping_t, t, c["Target.x"]),
                       fix_y - np.interp(ping_t, t, c["Target.y"]))
    raw_settled = raw_err[ping_t >= t[0] + scenario.SETTLING_TIME]

    has_settled = bool(settled.any())
    nan = math.nan
    s = Summary(
        distance_min=float(d.min()), distance_max=float(d.max()),
        settled_distance_min=float(d[settled].min()) if has_settled else nan,
        settled_distance_max=float(d[settled].max()) if has_settled else nan,
        settled_heading_error_max_deg=(math.degrees(float(psi_e[settled].max()))
                                       if has_settled else nan),
        ukf_rmse=_rms(ukf_err[settled]), raw_fix_rmse=_rms(raw_settled),
        pings=int(ping_t.size))
    lo, hi = scenario.DISTANCE_BAND
    coast = c["Controller.distance"] <= desired_distance
    after = f"t >= {scenario.SETTLING_TIME:g} s"
    undefined = f"no rows at {after}"  # what a claim on the settled part measures without one
    s.claims = [
        Claim(f"distance > l_l = {limit_distance:g} m throughout",
              f"min {s.distance_min:.2f} m", s.distance_min > limit_distance),
        Claim(f"target within sonar range l_m = {sonar_range:g} m throughout",
              f"max {s.distance_max:.2f} m", s.distance_max <= sonar_range),
        Claim(f"distance within [{lo:g}, {hi:g}] m for {after}",
              f"{s.settled_distance_min:.2f} .. {s.settled_distance_max:.2f} m"
              if has_settled else undefined,
              (lo <= s.settled_distance_min and s.settled_distance_max <= hi)
              if has_settled else None),
        Claim(f"|psi_e| <= {math.degrees(scenario.HEADING_ERROR_MAX):g} deg for {after}",
              f"max {s.settled_heading_error_max_deg:.3f} deg" if has_settled else undefined,
              (s.settled_heading_error_max_deg <= math.degrees(scenario.HEADING_ERROR_MAX))
              if has_settled else None),
        Claim(f"F = 0 whenever Z_e <= l_d = {desired_distance:g} m",
              f"max |F| there {float(np.abs(c['Controller.F'][coast]).max(initial=0.0)):.3g} N"
              f" over {int(coast.sum())} steps",
              bool(np.all(c["Controller.F"][coast] == 0.0))),
        Claim(f"the estimator (UKF) filters the sonar noise: RMSE <= 0.5 x raw fix RMSE "
              f"({after})",
              f"{shown(s.ukf_rmse, 3)} m vs {shown(s.raw_fix_rmse, 3)} m" if has_settled
              else undefined,
              (s.ukf_rmse <= 0.5 * s.raw_fix_rmse) if raw_settled.size and has_settled
              else None),
    ]
    return s


def shown(value: float, digits: int) -> str:
    """A figure with ``digits`` decimals, or n/a when the run does not define it (NaN:
    e.g. nothing after the settling time in a short run)."""
    return "n/a" if math.isnan(value) else f"{value:.{digits}f}"


def format_summary(s: Summary) -> str:
    """The human-readable summary printed at the end of a run."""
    after = f"after {scenario.SETTLING_TIME:g} s"
    lines = [
        f"distance AUV-target: {shown(s.distance_min, 2)} .. {shown(s.distance_max, 2)} m "
        f"({after}: {shown(s.settled_distance_min, 2)} .. "
        f"{shown(s.settled_distance_max, 2)} m)",
        f"heading error {after}: |psi_e| <= {shown(s.settled_heading_error_max_deg, 3)} deg",
        f"target position RMSE {after}: estimate {shown(s.ukf_rmse, 3)} m, "
        f"raw sonar fix {shown(s.raw_fix_rmse, 3)} m ({s.pings} valid pings)",
        "paper claims:",
    ]
    for claim in s.claims:
        verdict = {True: "PASS", False: "FAIL", None: "n/a "}[claim.passed]
        lines.append(f"  {verdict}  {claim.claim}: {claim.measured}")
    return "\n".join(lines)
