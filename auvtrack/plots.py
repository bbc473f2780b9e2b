"""Figures of a tracking run (after the paper's Figs. 4, 6, 8 and 9), as PNG files."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from auvtrack import scenario


def write_figures(columns: dict[str, np.ndarray], out_dir: Path,
                  limit_distance: float = scenario.LIMIT_DISTANCE,
                  desired_distance: float = scenario.DESIRED_DISTANCE,
                  sonar_range: float = scenario.SONAR_RANGE) -> list[Path]:
    """Write trajectory.png, distance.png, heading.png and controls.png; return their paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c, t = columns, columns["time"]
    paths = []

    def save(fig, name):
        path = Path(out_dir) / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    ax.plot(c["Target.x"], c["Target.y"], "r-", lw=1.2, label="target (true)")
    ax.plot(c["Estimator.x"], c["Estimator.y"], "b--", lw=0.8, label="target (UKF estimate)")
    ax.plot(c["Vehicle.x"], c["Vehicle.y"], "g-", lw=1.2, label="AUV")
    ax.plot(c["Vehicle.x"][0], c["Vehicle.y"][0], "go", label="AUV start")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="Target tracking (Fig. 4)", aspect="equal")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, "trajectory.png")

    distance = np.hypot(c["Vehicle.x"] - c["Target.x"], c["Vehicle.y"] - c["Target.y"])
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    ax.plot(t, distance, "k-", lw=1.0, label="true distance")
    ax.plot(t, c["Controller.distance"], "b:", lw=0.8, label="Z_e (to the estimate)")
    for value, style, name in ((limit_distance, "r--", "l_l"), (desired_distance, "g--", "l_d"),
                               (sonar_range, "m--", "l_m")):
        ax.axhline(value, color=style[0], ls="--", lw=0.8, label=f"{name} = {value:g} m")
    ax.set(xlabel="time [s]", ylabel="distance [m]", title="Distance AUV-target (Fig. 9)")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, "distance.png")

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.0, 5.0), sharex=True)
    ax1.plot(t, np.degrees(c["Vehicle.psi"]), "k-", lw=1.0, label="heading psi")
    ax1.set(ylabel="heading [deg]", title="Heading and heading error (Fig. 8)")
    ax2.plot(t, np.degrees(c["Controller.psi_e"]), "b-", lw=0.8, label="psi_e")
    limit = math.degrees(scenario.HEADING_ERROR_MAX)
    ax2.axhline(limit, color="r", ls="--", lw=0.8, label=f"+-{limit:g} deg")
    ax2.axhline(-limit, color="r", ls="--", lw=0.8)
    ax2.set(xlabel="time [s]", ylabel="heading error [deg]")
    for ax in (ax1, ax2):
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)
    save(fig, "heading.png")

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.0, 5.0), sharex=True)
    ax1.plot(t, c["Controller.F"], "k-", lw=0.8)
    ax1.set(ylabel="F [N]", title="Control force and yaw torque (Fig. 6)")
    ax2.plot(t, c["Controller.T"], "b-", lw=0.8)
    ax2.set(xlabel="time [s]", ylabel="T [N m]")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    save(fig, "controls.png")
    return paths
