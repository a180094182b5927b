"""The figure of a run's report (PNG, matplotlib's Agg backend: no display needed).

One column of panels over ticks, each drawn only where it applies: distance to
the target, clearance (penetration negative), head joint angles against their
limits, RULA neck score, visibility of the target. A value holds from the tick
it was published at to the next one, so series are drawn as steps.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")  # before pyplot: render to files only

import matplotlib.pyplot as plt
import numpy as np

from ardoise.recordings.report.measures import RULA_NECK_HIGH

if TYPE_CHECKING:  # annotations only: scenario imports this module for its figure
    from matplotlib.axes import Axes

    from ardoise.recordings.report.scenario import Report, Series

_COLOURS = ("tab:blue", "tab:orange", "tab:green")
_STEPS = "steps-post"


def _step(ax: Axes, ticks: np.ndarray, values: np.ndarray, **style: Any) -> None:  # style: matplotlib's Line2D properties
    """Draw values held from each tick to the next; the last one through its tick."""
    ax.plot(np.append(ticks, ticks[-1] + 1), np.append(values, values[-1]), drawstyle=_STEPS, **style)


def _spans(ax: Axes, ticks: np.ndarray, mask: np.ndarray, label: str, **style: Any) -> None:  # style: matplotlib's Rectangle properties
    """Shade the ticks where ``mask`` holds, each up to the next tick."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(ticks[a], ticks[b - 1] + 1, label=label if k == 0 else None, **style)


def plot(report: Report, path: str | Path, dpi: int = 100) -> Path:
    """Draw ``report``'s panels into the PNG file ``path``; returns the path."""
    s, d = report.series, report.data
    panels = [_distance]
    if np.isfinite(s.signed_clearance_m).any():
        panels.append(_clearance)
    for name in s.heads:
        panels.append(lambda ax, s, name=name: _head(ax, s, name))
        if s.heads[name].neck_score is not None:
            panels.append(lambda ax, s, name=name: _neck(ax, s, name))
    if s.visible is not None:
        panels.append(_visibility)
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 2.4 * len(panels) + 0.8), sharex=True, squeeze=False)
    for draw, ax in zip(panels, axes[:, 0]):
        draw(ax, s)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small", framealpha=0.8)
    axes[-1, 0].set_xlabel("tick")
    axes[-1, 0].set_xlim(0, int(s.ticks[-1]) + 1)
    reached = {True: "reached", False: "not reached", None: "outcome unknown"}[d["reached"]]
    fig.suptitle(f"{d['run_id']} ({d['scene']}): {reached} in {d['ticks']} ticks, path {d['path_length_m']} m")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=dpi, format="png")
    plt.close(fig)
    return out


def _distance(ax: Axes, s: Series) -> None:
    where = "leader" if s.distance_from == "base" else f"leader's {s.distance_from}"
    _step(ax, s.ticks, s.distance_m, color="tab:blue", label=f"{where} to target")
    if s.tolerance_m is not None:
        ax.axhline(s.tolerance_m, color="tab:green", linestyle="--", linewidth=1, label=f"tolerance {s.tolerance_m:g} m")
    ax.set_ylabel("distance [m]")
    ax.set_ylim(bottom=0)


def _clearance(ax: Axes, s: Series) -> None:
    c = s.signed_clearance_m
    _step(ax, s.ticks, c, color="tab:blue", label="clearance (penetration < 0)")
    inside = np.nan_to_num(c, nan=0.0) < 0
    if inside.any():
        _spans(ax, s.ticks, inside, "penetration", color="tab:red", alpha=0.2, linewidth=0)
    if np.isfinite(c).any() and not inside.any():
        k = int(np.nanargmin(c))
        ax.plot([s.ticks[k]], [c[k]], "v", color="tab:red", label=f"min clearance {c[k]:.4g} m")
    ax.axhline(0, color="black", linewidth=0.8)
    ax.set_ylabel("clearance [m]")


def _head(ax: Axes, s: Series, name: str) -> None:
    h = s.heads[name]
    for k, (label, colour) in enumerate(zip(h.labels, _COLOURS)):
        _step(ax, s.ticks, h.angles_deg[:, k], color=colour, label=label)
        for limit in (h.lower_deg[k], h.upper_deg[k]):
            if np.isfinite(limit):
                ax.axhline(limit, color=colour, linestyle=":", linewidth=1)
    ax.set_ylabel(f"{name} head [deg]")
    ax.set_title(f"{name} ({h.model}): head joint, limits dotted", fontsize="small", loc="left")


def _neck(ax: Axes, s: Series, name: str) -> None:
    neck = s.heads[name].neck_score
    assert neck is not None  # plot() draws this panel for a manikin only
    score = neck.astype(float)
    score[score == 0] = np.nan
    _step(ax, s.ticks, score, color="tab:purple", label="RULA neck score")
    ax.axhline(RULA_NECK_HIGH, color="tab:red", linestyle="--", linewidth=1, label=f"score {RULA_NECK_HIGH}")
    ax.set_ylim(0.5, 6.5)
    ax.set_yticks(range(1, 7))
    ax.set_ylabel("RULA neck")


def _visibility(ax: Axes, s: Series) -> None:
    assert s.visible is not None and s.off_axis_deg is not None  # plot() draws this panel for a viewer only
    _step(ax, s.ticks, s.off_axis_deg, color="tab:blue", label="target off the vision axis")
    ax.axhline(s.fov_half_angle_deg, color="tab:gray", linestyle="--", linewidth=1, label=f"field of view ±{s.fov_half_angle_deg:g}°")
    top = max(float(np.nanmax(s.off_axis_deg)) if np.isfinite(s.off_axis_deg).any() else 0.0, s.fov_half_angle_deg) * 1.1
    _spans(ax, s.ticks, s.visible, "target visible", color="tab:green", alpha=0.25, linewidth=0)
    if s.unobstructed is not None:
        _spans(ax, s.ticks, ~s.unobstructed, "sight line cut", color="tab:red", alpha=0.15, linewidth=0)
    ax.set_ylim(0, top)
    ax.set_ylabel(f"{s.viewer} sight [deg]")
