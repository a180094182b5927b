"""Checks of a launch file's ``fmus`` section, run when the launch file is loaded.

```yaml
fmus:
  - name: joint                      # its worker process is fmu/<name>; its outputs go on plant/<name>
    file: damped_joint.fmu           # relative to the launch file
    step_s: null                     # doStep size [s]; default: the tick period (it must divide it)
    inputs: {torque: "input/spacemouse.sample.translation[0]"}   # FMU input <- a number on the blackboard
    outputs: [angle, velocity]       # published each tick on plant/joint
    parameters: {damping: 0.5}       # start values
    timeout_s: 10.0                  # longest wait for one answer of its worker
```

Each error names the launch file, the field and its line, like the rest of
``core/spec/launch.py``: a missing or non-FMU file, an FMU without co-simulation or
without a binary for this platform, an unknown variable (the message lists
the FMU's variables), a source that is not a number on the blackboard.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import msgspec

from ardoise.errors import SpecError
from ardoise.sim.fmu import inputs as fmu_inputs
from ardoise.sim.fmu.plant import substeps_of
from ardoise.sim.fmu.slave import FmuError, describe, mapping_problems
from ardoise.spec import limits

_NAME_OK = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")

Err = Callable[[tuple, str], SpecError]


def check_fmus(fmus: list[Any], tick_hz: float, base: Path, err: Err) -> list[Any]:
    """Check every entry; return them with ``file`` made absolute. ``err(path, reason)``
    builds the error for ``fmus<path>``."""
    out = []
    seen: dict[str, int] = {}
    for i, f in enumerate(fmus):
        if not f.name or not set(f.name) <= _NAME_OK:
            raise err((i, "name"), f"must be letters, digits, '-' or '_', got {f.name!r}")
        if f.name in seen:
            raise err((i, "name"), f"duplicate FMU name {f.name!r} (first at fmus[{seen[f.name]}])")
        seen[f.name] = i
        problem = limits.TIMEOUT_S.problem(f.timeout_s)
        if problem:
            raise err((i, "timeout_s"), problem)
        problem = None if f.step_s is None else limits.STEP_S.problem(f.step_s)
        if problem:
            raise err((i, "step_s"), problem)
        for var, value in f.parameters.items():
            if isinstance(value, float) and not math.isfinite(value):  # a launch file has none (specfile), a hand-made entry may
                raise err((i, "parameters", var), f"must be a finite number, got {value}")
        try:
            _, n = substeps_of(f.step_s, tick_hz)
        except ValueError as exc:
            raise err((i, "step_s"), str(exc)) from None
        if n > limits.MAX_SUBSTEPS:
            raise err((i, "step_s"), f"expected at most {limits.MAX_SUBSTEPS} steps per tick, got {n} (1/{tick_hz:g} s in steps of {f.step_s!r} s)")
        if not f.outputs:
            raise err((i, "outputs"), "name at least one FMU variable to publish on plant/" + f.name)
        if len(set(f.outputs)) != len(f.outputs):
            raise err((i, "outputs"), f"lists a variable twice: {f.outputs}")
        for var, text in f.inputs.items():
            try:
                fmu_inputs.parse(text)
            except fmu_inputs.SourceError as exc:
                raise err((i, "inputs", var), str(exc)) from None
        p = Path(f.file).expanduser()
        path = p if p.is_absolute() else (base / p).resolve()
        try:
            desc = describe(path)
        except FmuError as exc:
            raise err((i, "file"), str(exc)) from None
        problems = mapping_problems(desc, list(f.inputs), list(f.outputs), dict(f.parameters))
        if problems:
            (field, name), reason = problems[0]
            where = (i, field, name) if field != "outputs" else (i, field, list(f.outputs).index(name))
            raise err(where, reason)
        out.append(msgspec.structs.replace(f, file=str(path)))
    return out
