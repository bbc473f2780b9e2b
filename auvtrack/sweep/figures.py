"""Campaign figures (PNG, the size of every auvtrack figure) in ``OUT/plots/``:

* ``<metric>_vs_<parameter>.png``: each finished run's metric against each varied
  parameter (grid and random), with the mean per value for grid parameters;
* ``pass_rate.png``: the share of runs meeting every paper claim, per grid point.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from auvtrack.plots import _figure, _save


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def write_figures(rows: list[dict], aggregate: list[dict], campaign, plot_metrics: list[str],
                  out_dir: Path) -> list[Path]:
    folder = Path(out_dir) / "plots"
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.png"):
        old.unlink()
    ok = [r for r in rows if r["status"] == "ok"]
    paths = []
    for metric in plot_metrics:
        for param in campaign.swept:
            pairs = [(r[param], r.get(metric)) for r in ok
                     if _number(r[param]) and _number(r.get(metric))]
            if not pairs:
                continue
            x, y = (np.asarray(v, dtype=float) for v in zip(*pairs))
            fig, (ax,) = _figure()
            ax.plot(x, y, "o", ms=4, alpha=0.6, color="tab:blue", label="runs")
            if param in campaign.grid:
                xs = sorted(set(x.tolist()))
                ax.plot(xs, [float(np.mean(y[x == v])) for v in xs], "k-", lw=1.2, label="mean")
            ax.set(xlabel=param, ylabel=metric, title=f"{campaign.name}: {metric} against {param}")
            ax.legend(loc="best", fontsize=8)
            paths.append(_save(fig, folder / f"{_safe(metric)}_vs_{_safe(param)}.png"))
    if aggregate and any("claims_pass_rate" in a for a in aggregate):
        grid = list(campaign.grid)
        labels = [", ".join(f"{g.split('.')[-1]}={_short(a[g])}" for g in grid) or "all runs"
                  for a in aggregate]
        rates = [a.get("claims_pass_rate", math.nan) for a in aggregate]
        fig, (ax,) = _figure()
        pos = np.arange(len(rates))
        ax.bar(pos, [0.0 if math.isnan(r) else r for r in rates], color="tab:green")
        ax.set_xticks(pos, labels, rotation=30 if len(labels) > 3 else 0, ha="right"
                      if len(labels) > 3 else "center", fontsize=7)
        ax.set(ylim=(0.0, 1.05), ylabel="share of runs meeting every claim",
               title=f"{campaign.name}: pass rate per grid point")
        paths.append(_save(fig, folder / "pass_rate.png"))
    return paths


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _short(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)
