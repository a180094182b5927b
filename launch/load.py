"""Load and check a launch file: the one entry every command uses to compose a run.

``ardoise.spec.launch.parse`` checks the file against its schema, ranges and names; this adds
what needs the floors below it, at load time rather than when a process starts (each error
names the file, the field and the line):

* an agent's ``kind``: a built-in one (``agents/registry.py``) or ``module:Class``;
* a device's axis shaping and button actions, as its process will build them, and the
  agents its buttons name;
* a capture player's file (C3D or BVH: readable, with frames) and its mapping's names
  against the file's markers or joints, as its process will read them;
* the physics section's names against the scene body's model (``sim/physics/config.py``);
* the FMUs: files, variables, types, sources (``sim/fmu/checks.py``).
"""

from __future__ import annotations

import os
from pathlib import Path

import msgspec

from ardoise.agents.registry import BUILTIN
from ardoise.devices.bvh import read_bvh
from ardoise.devices.c3d import read_c3d
from ardoise.devices.mapping import load_mapping
from ardoise.devices.shaping import ButtonMap, Shaping
from ardoise.errors import ArdoiseError, InvalidParameter, SpecError
from ardoise.sim.fmu.checks import check_fmus
from ardoise.sim.physics.config import check_launch
from ardoise.spec import limits
from ardoise.spec.launch import DeviceEntry, Launch, Parsed, parse


def load(path: str | os.PathLike[str], run_id: str | None = None) -> Launch:
    """The launch file at ``path``, checked; raises :class:`SpecError` naming field and line."""
    parsed = parse(path, run_id)
    spec = parsed.launch.spec
    agents = [a.name for a in spec.agents]
    for i, a in enumerate(spec.agents):
        if ":" not in a.kind and a.kind not in BUILTIN:
            raise parsed.error(("agents", i, "kind"), f"unknown agent kind {a.kind!r}: expected one of {', '.join(sorted(BUILTIN))} or module:Class")
    for i, d in enumerate(spec.devices):
        _check_device_io(d, ("devices", i), agents, parsed)
        if d.kind in ("c3d", "bvh"):
            _check_capture(d, ("devices", i), parsed)
    if spec.physics is not None:  # the names it uses, against the scene body's model
        check_launch(spec.physics, spec.scene, parsed.error)
    if spec.fmus:
        base = Path(parsed.launch.base_dir)
        fmus = check_fmus(spec.fmus, spec.tick_hz, base, lambda p, reason: parsed.error(("fmus", *p), reason))
        spec = msgspec.structs.replace(spec, fmus=fmus)
        return msgspec.structs.replace(parsed.launch, spec=spec)
    return parsed.launch


def _check_capture(d: DeviceEntry, at: tuple[str | int, ...], parsed: Parsed) -> None:
    """A capture player's file and mapping, read as its device process will read them."""
    try:
        clip = read_c3d(d.file) if d.kind == "c3d" else read_bvh(d.file)
    except ArdoiseError as exc:
        raise parsed.error(at + ("file",), str(exc)) from None
    if d.mapping:
        try:
            load_mapping(d.mapping).check(clip)
        except ArdoiseError as exc:
            raise parsed.error(at + ("mapping",), str(exc)) from None


def _check_device_io(d: DeviceEntry, at: tuple, agents: list[str], parsed: Parsed) -> None:
    """A device's axis shaping and button actions, as its process will build them (devices/shaping.py)."""
    sh = d.shaping
    try:
        Shaping(sh.dead_zone, sh.sensitivity, sh.axes, sh.full_scale)
    except InvalidParameter as exc:
        raise parsed.error(at + ("shaping",), str(exc)) from None
    try:
        actions = ButtonMap(d.buttons).actions
    except InvalidParameter as exc:
        raise parsed.error(at + ("buttons",), str(exc)) from None
    for button, action in actions.items():
        path = at + ("buttons",)
        r = {"rate": limits.RATE, "delta_pos": limits.DELTA_POS, "delta_or": limits.DELTA_OR}.get(action.kind)
        value = action.value
        if action.kind == "rate" and value is not None and float(value).is_integer():
            value = int(value)
        if r is not None and (problem := r.problem(value)):
            raise parsed.error(path, f"button {button}: {action.kind} {problem}")
        if action.kind in ("pause", "work", "rate") and action.agent not in agents:
            raise parsed.error(path, f"button {button}: unknown agent {action.agent!r}; agents: {', '.join(agents) or 'none'}")


__all__ = ["load", "SpecError"]
