"""Figures as PNG files: the paper's Figs. 4-9 for a tracking run, and any recorded
variables of any run (``plot_variables``).

All figures are FIGSIZE inches at DPI, so every PNG is the same size (FIG_PIXELS).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import numpy as np

from auvtrack import scenario
from auvtrack.claims import Limits, raw_fixes
from auvtrack.paths import write_whole

FIGSIZE = (7.2, 4.8)       # inches
DPI = 100
FIG_PIXELS = (720, 480)    # width, height of every PNG
ZOOM_WINDOW = 60.0         # s: the enlarged view (Fig. 5) shows the last minute


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: Path) -> Path:
    try:
        return write_whole(path, lambda partial: fig.savefig(partial, dpi=DPI,
                                                             format=path.suffix[1:]))
    finally:
        _pyplot().close(fig)


def _figure(rows: int = 1):
    fig, axes = _pyplot().subplots(rows, 1, figsize=FIGSIZE, sharex=rows > 1,
                                   layout="constrained")
    axes = list(np.atleast_1d(axes))
    for ax in axes:
        ax.grid(alpha=0.3)
    return fig, axes


def _tracks(ax, c, window: np.ndarray):
    fix_t, fix_x, fix_y = raw_fixes(c)
    in_window = (fix_t >= c["time"][window][0]) & (fix_t <= c["time"][window][-1])
    ax.plot(fix_x[in_window], fix_y[in_window], ".", color="0.6", ms=2,
            label="raw sonar fixes")
    ax.plot(c["Target.x"][window], c["Target.y"][window], "r-", lw=1.4, label="target (true)")
    ax.plot(c["Estimator.x"][window], c["Estimator.y"][window], "b--", lw=1.0,
            label="target (estimate)")


def fig_trajectory(c, limits: Limits, path: Path) -> Path:
    """Fig. 4: target, AUV, estimate and raw sonar fixes in the plane."""
    fig, (ax,) = _figure()
    everything = np.ones_like(c["time"], dtype=bool)
    _tracks(ax, c, everything)
    ax.plot(c["Vehicle.x"], c["Vehicle.y"], "g-", lw=1.2, label="AUV")
    ax.plot(c["Vehicle.x"][0], c["Vehicle.y"][0], "go", label="AUV start")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="Fig. 4: target tracking")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    return _save(fig, path)


def fig_enlarged(c, limits: Limits, path: Path) -> Path:
    """Fig. 5: the last ZOOM_WINDOW seconds of the target's track, fixes and estimate."""
    fig, (ax,) = _figure()
    window = c["time"] >= c["time"][-1] - ZOOM_WINDOW
    _tracks(ax, c, window)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x [m]", ylabel="y [m]",
           title=f"Fig. 5: enlarged, t >= {c['time'][window][0]:g} s")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    return _save(fig, path)


def _two_panels(c, top: str, bottom: str, top_label: str, bottom_label: str, title: str,
                path: Path) -> Path:
    """Two columns of results against time, one above the other."""
    fig, (ax1, ax2) = _figure(2)
    ax1.plot(c["time"], c[top], "k-", lw=0.8)
    ax1.set(ylabel=top_label, title=title)
    ax2.plot(c["time"], c[bottom], "b-", lw=0.8)
    ax2.set(xlabel="time [s]", ylabel=bottom_label)
    return _save(fig, path)


def fig_controls(c, limits: Limits, path: Path) -> Path:
    """Fig. 6: control force F and yaw torque T."""
    return _two_panels(c, "Controller.F", "Controller.T", "F [N]", "T [N m]",
                       "Fig. 6: control force and yaw torque", path)


def fig_velocities(c, limits: Limits, path: Path) -> Path:
    """Fig. 7: surge u and sway v of the AUV (over ground, body frame)."""
    return _two_panels(c, "Vehicle.u", "Vehicle.v", "surge u [m/s]", "sway v [m/s]",
                       "Fig. 7: surge and sway of the AUV", path)


def fig_heading(c, limits: Limits, path: Path) -> Path:
    """Fig. 8: heading psi and heading error psi_e, with the paper's 2 deg bound."""
    fig, (ax1, ax2) = _figure(2)
    ax1.plot(c["time"], np.degrees(c["Vehicle.psi"]), "k-", lw=1.0)
    ax1.set(ylabel="heading psi [deg]", title="Fig. 8: heading and heading error")
    ax2.plot(c["time"], np.degrees(c["Controller.psi_e"]), "b-", lw=0.8, label="psi_e")
    bound = math.degrees(scenario.HEADING_ERROR_MAX)
    for sign in (1, -1):
        ax2.axhline(sign * bound, color="r", ls="--", lw=0.8,
                    label=f"+-{bound:g} deg" if sign > 0 else None)
    ax2.set(xlabel="time [s]", ylabel="psi_e [deg]")
    ax2.legend(loc="upper right", fontsize=8)
    return _save(fig, path)


def fig_distance(c, limits: Limits, path: Path) -> Path:
    """Fig. 9: distance AUV-target with the l_l, l_d and l_m bands."""
    fig, (ax,) = _figure()
    t = c["time"]
    ax.axhspan(0.0, limits.limit_distance, color="r", alpha=0.08)
    ax.axhspan(limits.sonar_range, 1.15 * limits.sonar_range, color="m", alpha=0.08)
    ax.plot(t, np.hypot(c["Vehicle.x"] - c["Target.x"], c["Vehicle.y"] - c["Target.y"]),
            "k-", lw=1.0, label="true distance")
    ax.plot(t, c["Controller.distance"], "b:", lw=0.8, label="Z_e (to the estimate)")
    for value, color, name in ((limits.limit_distance, "r", "l_l"),
                               (limits.desired_distance, "g", "l_d"),
                               (limits.sonar_range, "m", "l_m")):
        ax.axhline(value, color=color, ls="--", lw=0.8, label=f"{name} = {value:g} m")
    ax.set(xlabel="time [s]", ylabel="distance [m]", ylim=(0.0, 1.15 * limits.sonar_range),
           title="Fig. 9: distance between target and AUV")
    ax.legend(loc="lower right", fontsize=8, ncols=2)
    return _save(fig, path)


# file name -> (caption, figure function)
PAPER_FIGURES: dict[str, tuple[str, Callable]] = {
    "fig4_trajectory.png": ("Target, AUV, the estimate and raw sonar fixes", fig_trajectory),
    "fig5_enlarged.png": ("Enlarged view of the last minute", fig_enlarged),
    "fig6_controls.png": ("Control force F and yaw torque T", fig_controls),
    "fig7_velocities.png": ("Surge u and sway v", fig_velocities),
    "fig8_heading.png": ("Heading psi and heading error psi_e", fig_heading),
    "fig9_distance.png": ("Distance AUV-target with l_l, l_d, l_m", fig_distance),
}


def write_paper_figures(columns: dict[str, np.ndarray], out_dir: Path,
                        limits: Limits = Limits()) -> list[Path]:
    """Write Figs. 4-9 into out_dir; return their paths."""
    return [make(columns, limits, Path(out_dir) / name)
            for name, (_, make) in PAPER_FIGURES.items()]


def plot_variables(columns: dict[str, np.ndarray], names: list[str], path: Path,
                   xy: bool = False) -> Path:
    """Plot ``names`` against time, or (``xy``) names[1:] against names[0]."""
    fig, (ax,) = _figure()
    x_name = names[0] if xy else "time"
    for name in (names[1:] if xy else names):
        ax.plot(columns[x_name], columns[name], lw=1.0, label=name)
    ax.set(xlabel=x_name + (" [s]" if x_name == "time" else ""))
    if len(names) - xy > 1:
        ax.legend(loc="best", fontsize=8)
    else:
        ax.set(ylabel=names[-1])
    return _save(fig, path)
