"""Each FMU on its own, driven by input signals in fmpy.simulate_fmu, reproduces the pure
component driven with the same inputs, to 1e-12 relative: the FMU runs the same code, but
fmpy's linear input interpolation at a sample time t_k computes v_{k-1} + (v_k - v_{k-1}),
which can differ from v_k in the last bit. The UKF's sigma-point weights (alpha = 1e-3:
W0 ~ -1e6) amplify such bits, so the estimator is compared to 1e-9 relative.

Semantics checked (fmpy applies the inputs of t_k before doStep(t_k, h), records the row
after initialization and after each step): row 0 is the output after initialization, row
k+1 the output of doStep(t_k, h) on the inputs of t_k.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from components.controller import TrackingController
from components.estimator import TargetEstimator
from components.sonar import Sonar
from components.target import CircularTarget
from components.vehicle import InfanteCoefficients, Vehicle
from fmus.contract import ROLES

H = 0.1
N = 300                      # 30 s
T = np.arange(N + 1) * H
DT = np.diff(T)
RUNNER = Path(__file__).with_name("fmu_runner.py")


def run_fmu(fmu: Path, tmp_path: Path, inputs=None, params=None) -> np.ndarray:
    case = tmp_path / "case.npz"
    np.savez(case, inputs=inputs if inputs is not None else np.array([]),
             params=json.dumps(params or {}), stop_time=N * H, step=H)
    out = tmp_path / "out.npy"
    proc = subprocess.run([sys.executable, str(RUNNER), str(fmu), str(case), str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    result = np.load(out)
    assert len(result) == N + 1 and np.allclose(result["time"], T)
    return result


def signals(**columns) -> np.ndarray:
    dtype = [("time", np.float64)] + [(k, np.asarray(v).dtype) for k, v in columns.items()]
    arr = np.zeros(N + 1, dtype=dtype)
    arr["time"] = T
    for name, values in columns.items():
        arr[name] = values
    return arr


def assert_matches(result: np.ndarray, expected: list[dict], role: str, rtol=1e-12):
    names = [v.name for v in ROLES[role].outputs]
    for name in names:
        want = np.array([row[name] for row in expected], dtype=float)
        got = result[name].astype(float)
        close = np.isclose(got, want, rtol=rtol, atol=rtol)
        assert close.all(), (name, np.flatnonzero(~close)[:5], got[~close][:3], want[~close][:3])


def test_target(build_dir, tmp_path):
    params = {"center_x": 10.0, "center_y": -5.0, "radius": 40.0, "angular_rate": 0.02,
              "phase": 0.3}
    result = run_fmu(build_dir / "fmus" / "Target.fmu", tmp_path, params=params)
    model = CircularTarget(**params)
    assert_matches(result, [model.state(t)._asdict() for t in T], "target")


def test_vehicle(build_dir, tmp_path):
    force = 100.0 + 50.0 * np.sin(0.05 * T)
    torque = 20.0 * np.sin(0.3 * T)
    params = {"x0": 270.0, "y0": 310.0, "psi0": -0.3, "current_speed": 0.2,
              "current_direction": 1.0, "internal_step": 0.025, "m11": 230.0}
    result = run_fmu(build_dir / "fmus" / "Vehicle.fmu", tmp_path,
                     signals(F=force, T=torque), params)
    coefficients = InfanteCoefficients(m11=230.0)
    model = Vehicle(coefficients, **{k: v for k, v in params.items() if k != "m11"})
    expected = [model.outputs()._asdict()]
    for k in range(N):
        model.step(DT[k], force[k], torque[k])
        expected.append(model.outputs()._asdict())
    assert_matches(result, expected, "vehicle")
    assert result["x"][-1] != result["x"][0]


def _sonar_geometry():
    """AUV sailing away so that the target leaves the 60 m range during the run."""
    return dict(auv_x=270.0 - 2.5 * T, auv_y=310.0 - 0.5 * T, auv_psi=-0.2 + 0.01 * T,
                target_x=300.0 + 3.0 * np.sin(0.1 * T), target_y=300.0 + 0.0 * T)


def _sonar_rows(model: Sonar, geometry: dict):
    """The sonar adapter's schedule: ping at the initial time, then any ping due in [t, t+h)."""
    at = lambda k: [geometry[n][k] for n in ("auv_x", "auv_y", "auv_psi", "target_x", "target_y")]
    model.reset(0.0)
    rows = [model.ping(0.0, *at(0))]
    for k in range(N):
        if model.due(T[k], DT[k]):
            model.ping(T[k], *at(k))
        rows.append(model.held)
    return rows


def _as_sonar_outputs(ping) -> dict:
    return {"range": ping.range, "bearing": ping.bearing, "valid": ping.valid,
            "ping_count": ping.count, "ping_time": ping.time, "sensor_x": ping.sensor_x,
            "sensor_y": ping.sensor_y, "sensor_psi": ping.sensor_psi}


def test_sonar(build_dir, tmp_path):
    params = {"seed": 42, "sample_period": 0.3, "sigma_range": 0.7}
    geometry = _sonar_geometry()
    result = run_fmu(build_dir / "fmus" / "Sonar.fmu", tmp_path, signals(**geometry), params)
    rows = _sonar_rows(Sonar(**params), geometry)
    assert_matches(result, [_as_sonar_outputs(p) for p in rows], "sonar")
    assert result["valid"][0] and not result["valid"][-1]      # the target left the range
    assert result["ping_count"][-1] == 100        # pings at 0, 0.3, ..., 29.7 s


def test_estimator(build_dir, tmp_path):
    geometry = _sonar_geometry()
    pings = [_as_sonar_outputs(p) for p in _sonar_rows(Sonar(seed=3), geometry)]
    columns = {name: np.array([p[name] for p in pings]) for name in
               ("range", "bearing", "sensor_x", "sensor_y", "sensor_psi")}
    columns["valid"] = np.array([p["valid"] for p in pings], dtype=bool)
    columns["ping_count"] = np.array([p["ping_count"] for p in pings], dtype=np.int32)
    params = {"accel_psd": 0.01}
    result = run_fmu(build_dir / "fmus" / "Estimator.fmu", tmp_path, signals(**columns),
                     params)
    model = TargetEstimator(**params)

    def observe(k):
        model.observe(int(columns["ping_count"][k]), bool(columns["valid"][k]),
                      *(columns[n][k] for n in ("range", "bearing", "sensor_x", "sensor_y",
                                                "sensor_psi")))
    observe(0)
    expected = [model.estimate()._asdict()]
    for k in range(N):
        observe(k)
        model.predict(DT[k])
        expected.append(model.estimate()._asdict())
    assert_matches(result, expected, "estimator", rtol=1e-15)
    assert result["initialized"][0]          # initialised from the ping of initialization


def test_controller(build_dir, tmp_path):
    columns = dict(target_x=300.0 + 0.4 * T, target_y=300.0 + 0.0 * T,
                   target_valid=T >= 1.0, x=250.0 + 0.3 * T, y=290.0 + 0.0 * T,
                   psi=0.1 * np.sin(0.2 * T), r=0.02 * np.cos(0.2 * T))
    params = {"surge_ki": 2.0, "heading_ki": 5.0}
    result = run_fmu(build_dir / "fmus" / "Controller.fmu", tmp_path, signals(**columns),
                     params)
    model = TrackingController(**params)
    at = lambda k: [columns[n][k] for n in ("target_x", "target_y", "target_valid", "x", "y",
                                            "psi", "r")]
    expected = [model.command(*at(0))._asdict()]
    for k in range(N):
        expected.append(model.update(DT[k], *at(k))._asdict())
    renamed = [{"F": e["force"], "T": e["torque"], **e} for e in expected]
    assert_matches(result, renamed, "controller")
    assert result["mode"][0] == 0 and result["F"].max() > 0
