"""The physics mode's figures and figures of merit, from recordings (``world/physics``, ``world/feasibility``).

``ardoise physics-report run.mcap [other.mcap ...]`` writes ``<stem>.physics.png`` and
``<stem>.physics.json`` beside the first recording (or into ``--out``); several
recordings go on the same axes (the drilling gesture guide off and guide on, Figure 16).
Panels, each where it applies:

* the guides' axis errors [deg] over the ticks (Figure 16: the drill's axis against the
  hole's), shaded where the guide was on, with the RMS after the first 0.5 s;
* the heights of the control points near an obstacle top against that top (Figure 18:
  the hand on the table), and the skin's smallest distance to each obstacle;
* the smallest distance between self-collision pairs (Figure 17);
* the feasibility warnings (which control point, when).

Matplotlib's Agg backend: no display needed.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from ardoise.bus import codec, keys
from ardoise.bus import messages as m
from ardoise.bus.mcapfile import Recording, RecordingError, read

SETTLE_S = 0.5  # the first half second is left out of the RMS figures (the manikin settles)


@dataclass
class Run:
    """One recording's physics series, by tick."""

    name: str
    tick_hz: float
    ticks: np.ndarray
    states: list
    warnings: dict[int, list[str]]
    scene: m.Scene
    tops: dict[str, float] = field(default_factory=dict)  # obstacle -> the z of its top face [m]
    activation_m: float = 0.02  # the contacts' activation distance (distances above it are lower bounds)

    def guide(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(axis error [rad], on) of guide ``name`` over the ticks."""
        err = np.array([next(g.axis_error_rad for g in s.guides if g.name == name) for s in self.states])
        on = np.array([next(g.enabled for g in s.guides if g.name == name) for s in self.states])
        return err, on

    def point_z(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(height of the frame, height of its target) [m] of control point ``name``."""
        p = np.array([next(x.pose.position[2] for x in s.points if x.name == name) for s in self.states])
        t = np.array([next(x.target.position[2] for x in s.points if x.name == name) for s in self.states])
        return p, t


def load_run(path: str | Path) -> Run:
    rec = read(path)
    states = [codec.decode(keys.PHYSICS, r.payload, "recording") for r in rec.topic(keys.PHYSICS.name)]
    if not states:
        raise RecordingError(f"{path}: no {keys.PHYSICS.name} messages: not a physics-mode recording")
    scene = codec.decode(keys.SCENE, rec.topic(keys.SCENE.name)[0].payload, "recording")
    warnings: dict[int, list[str]] = {}
    for r in rec.topic(keys.FEASIBILITY.name):
        f = codec.decode(keys.FEASIBILITY, r.payload, "recording")
        warnings[f.tick] = [w.point for w in f.warnings]
    tick_hz = _tick_hz(rec)
    tops = {}
    for b in scene.bodies:
        if isinstance(b.shape, m.Box) and b.static:
            tops[b.name] = float(b.pose.position[2] + b.shape.size[2] / 2)  # axis-aligned boxes (tables, floors)
    try:
        activation = float(json.loads(rec.run["launch_json"])["spec"]["physics"]["contacts"]["activation_m"])
    except (KeyError, ValueError, TypeError):
        activation = 0.02
    return Run(rec.run.get("run_id", Path(path).stem), tick_hz, np.array([s.tick for s in states]), states, warnings, scene, tops, activation)


def _tick_hz(rec: Recording) -> float:
    try:
        return float(json.loads(rec.run["launch_json"])["spec"]["tick_hz"])
    except (KeyError, ValueError, TypeError):
        return 100.0


def _held(run: Run, ticks: dict[int, list[str]]) -> list[set[str]]:
    """The warnings in force at each tick of ``run`` (a value holds until the next one)."""
    out, now = [], set()
    for t in run.ticks:
        if int(t) in ticks:
            now = set(ticks[int(t)])
        out.append(now)
    return out


def summary(run: Run) -> dict:
    """Figures of merit of one run."""
    skip = run.ticks >= round(SETTLE_S * run.tick_hz)
    guides = {}
    for g in run.states[0].guides:
        err, on = run.guide(g.name)
        sel = skip & np.isfinite(err)
        guides[g.name] = {
            "rms_deg": math.degrees(math.sqrt(float(np.mean(np.square(err[sel]))))) if sel.any() else None,
            "rms_on_deg": math.degrees(math.sqrt(float(np.mean(np.square(err[sel & on]))))) if (sel & on).any() else None,
            "rms_off_deg": math.degrees(math.sqrt(float(np.mean(np.square(err[sel & ~on]))))) if (sel & ~on).any() else None,
            "max_deg": math.degrees(float(err.max())),
        }
    distance = {}
    for name in run.states[0].obstacle_distance_m:
        d = np.array([s.obstacle_distance_m.get(name, math.inf) for s in run.states])
        distance[name] = {"min_m": float(d.min()), "max_penetration_m": float(max(0.0, -d.min()))}
    held = _held(run, run.warnings)
    points = sorted({p for w in held for p in w})
    last = run.states[-1].energy
    return {
        "run": run.name,
        "ticks": int(run.ticks[-1]),
        "max_penetration_m": max(s.max_penetration_m for s in run.states),
        "limit_violations": sum(s.limit_violations for s in run.states),
        "self_distance_min_m": min((s.self_distance_m for s in run.states if s.self_distance_m != -1.0), default=None),
        "obstacles": distance,
        "guides": guides,
        "feasibility_warnings": {p: sum(p in w for w in held) for p in points},
        "energy": {
            "supplied_j": last.supplied_j,
            "stored_j": last.stored_j,
            "dissipated_j": last.dissipated_j,
            "worst_excess_j": last.worst_excess_j,
            "passive": all(s.energy.passive for s in run.states),
        },
    }


def _near_top(run: Run) -> list[tuple[str, str]]:
    """(control point, obstacle) pairs where the point comes within 0.15 m above an obstacle's top (not the floor)."""
    out = []
    for name, top in run.tops.items():
        if top <= 0.01:
            continue  # the floor
        for p in run.states[0].points:
            z, _ = run.point_z(p.name)
            if np.any((z > top - 0.01) & (z < top + 0.15)) and any(s.obstacle_distance_m.get(name, 1.0) < 0.01 for s in run.states):
                out.append((p.name, name))
    return out


def plot(runs: list[Run], path: str | Path, dpi: int = 100) -> Path:
    panels = []
    guides = [g.name for g in runs[0].states[0].guides]
    for g in guides:
        panels.append(("guide", g))
    for point, obstacle in _near_top(runs[0]):
        panels.append(("height", (point, obstacle)))
    if any(s.self_contacts > 0 for r in runs for s in r.states):  # only where the skin touched itself
        panels.append(("self", None))
    panels.append(("warnings", None))
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 2.6 * len(panels) + 0.8), sharex=True, squeeze=False)
    colours = ("tab:green", "tab:orange", "tab:blue", "tab:red")
    for (kind, what), ax in zip(panels, axes[:, 0]):
        for i, run in enumerate(runs):
            c = colours[i % len(colours)]
            if kind == "guide":
                err, on = run.guide(what)
                s = summary(run)["guides"][what]
                state = "on" if on.all() else ("off" if not on.any() else "switched")
                ax.plot(run.ticks, np.degrees(err), color=c, lw=1.0, label=f"{run.name}: guide {state}, RMS {s['rms_deg']:.3f}°")
                if on.any() and not on.all():
                    ax.fill_between(run.ticks, 0, np.degrees(err).max(), where=on, color=c, alpha=0.1, step="post", label="guide on")
                ax.set_ylabel(f"{what}\naxis error [deg]")
            elif kind == "height":
                point, obstacle = what
                z, target = run.point_z(point)
                ax.plot(run.ticks, z, color=c, lw=1.2, label=f"{run.name}: {point} height")
                ax.plot(run.ticks, target, color=c, lw=0.8, ls=":", label=f"{point} target height")
                top = run.tops[obstacle]
                ax.axhline(top, color="tab:orange", lw=1.5, label=f"{obstacle} top {top:.3f} m")
                pen = summary(run)["obstacles"][obstacle]["max_penetration_m"]
                ax.set_title(f"{point} against the {obstacle}: max penetration of the skin {pen * 1e3:.4f} mm", fontsize="small")
                ax.set_ylabel("height [m]")
            elif kind == "self":
                d = np.array([s.self_distance_m if s.self_distance_m != -1.0 else np.nan for s in run.states])
                d = np.minimum(d, run.activation_m)  # above the activation distance it is only a lower bound
                n = np.array([s.self_contacts for s in run.states])
                ax.plot(run.ticks, d * 1e3, color=c, lw=1.2, label=f"{run.name}: smallest self-collision distance [mm] (capped at {run.activation_m * 1e3:.0f})")
                ax.fill_between(run.ticks, 0, np.nanmax(d) * 1e3 if np.isfinite(d).any() else 1, where=n > 0, color=c, alpha=0.1, step="post", label="self-contacts active")
                ax.axhline(0.0, color="k", lw=0.8)
                ax.set_ylabel("self distance [mm]")
                twin = ax.twinx()
                twin.step(run.ticks, n, where="post", color=c, lw=0.8, ls="--")
                twin.set_ylabel("self-contacts (dashed)")
            else:
                held = _held(run, run.warnings)
                names = sorted({p for w in held for p in w}) or ["(none)"]
                for k, name in enumerate(names):
                    mask = np.array([name in w for w in held])
                    ax.fill_between(run.ticks, k + i * 0.3, k + i * 0.3 + 0.25, where=mask, color=c, step="post", label=f"{run.name}: {name}" if mask.any() else None)
                ax.set_yticks(range(len(names)), names)
                ax.set_ylabel("feasibility\nwarnings")
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize="small", framealpha=0.8)
    axes[-1, 0].set_xlabel("tick")
    fig.suptitle(" vs ".join(r.name for r in runs) + f" ({runs[0].scene.name})")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


@dataclass(frozen=True)
class Files:
    png: Path
    json: Path
    summaries: list[dict]


def write(paths: list[str | Path], out_dir: str | Path | None = None) -> Files:
    """Write the figure and the summaries of ``paths`` (beside the first one, or into ``out_dir``)."""
    runs = [load_run(p) for p in paths]
    first = Path(paths[0])
    folder = Path(out_dir) if out_dir is not None else first.parent
    folder.mkdir(parents=True, exist_ok=True)
    png = plot(runs, folder / f"{first.stem}.physics.png")
    summaries = [summary(r) for r in runs]
    js = folder / f"{first.stem}.physics.json"
    js.write_text(json.dumps(summaries if len(summaries) > 1 else summaries[0], indent=2, default=float) + "\n")
    return Files(png, js, summaries)


def lines(s: dict) -> list[str]:
    """A summary for people, one line each."""
    out = [f"  max penetration  {s['max_penetration_m'] * 1e3:.4f} mm (skin into obstacles or itself)", f"  joint limits     {s['limit_violations']} violations"]
    for name, g in s["guides"].items():
        on = f", on {g['rms_on_deg']:.3f}°" if g["rms_on_deg"] is not None else ""
        off = f", off {g['rms_off_deg']:.3f}°" if g["rms_off_deg"] is not None else ""
        out.append(f"  guide {name:10s} axis error RMS {g['rms_deg']:.3f}°{off}{on} (after {SETTLE_S} s)")
    if s["self_distance_min_m"] is not None:
        out.append(f"  self-collision   smallest distance {s['self_distance_min_m'] * 1e3:.4f} mm")
    warned = ", ".join(f"{p} ({n} ticks)" for p, n in s["feasibility_warnings"].items()) or "none"
    out.append(f"  feasibility      warnings: {warned}")
    e = s["energy"]
    out.append(f"  passivity        {'holds' if e['passive'] else 'BROKEN'}: supplied {e['supplied_j']:.3f} J, stored {e['stored_j']:.3f} J, dissipated {e['dissipated_j']:.3f} J")
    return out


__all__ = ["Files", "Run", "asdict", "load_run", "plot", "summary", "write", "lines"]
