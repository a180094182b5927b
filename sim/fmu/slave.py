"""FMI 2.0 and 3.0 co-simulation FMUs through fmpy.

:func:`describe` reads what an FMU offers without loading its binary (the
model description, the binaries in the archive) and refuses, with a message
that says what to do, a file that is not an FMU, an FMU without co-simulation,
one without a binary for this platform. :func:`mapping_problems` checks the
variables a launch file names against it, listing the FMU's variables.

:class:`Slave` is one instance of the FMU in *this* process: instantiate, set
the parameters, initialise at t = 0, then :meth:`Slave.step` once per tick
(``substeps`` doStep calls of ``step_s`` each). The sim never makes one
itself: each FMU runs in a worker process of its own (``fmu_worker.py``), so a
crashing FMU cannot take the sim down, and an FMU that can be instantiated only
once per process gets a process.

Communication points are computed as ``(tick * substeps + j) * step_s`` from
integers, never accumulated, so every run and its replay hand the FMU the same
doubles.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import zipfile
from ctypes import byref
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ardoise.errors import ArdoiseError, require

REAL = ("Real", "Float64")  # FMI 2.0, FMI 3.0
INTEGER = ("Integer", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
BOOLEAN = ("Boolean",)
OUTPUTS = ("output", "local")  # what may be read and published each tick
_LABELS = ["ok", "warning", "discard", "error", "fatal", "pending"]


class FmuError(ArdoiseError):
    """An FMU that cannot be used as asked, or a call into it that failed."""


@dataclass(frozen=True)
class Variable:
    name: str
    value_reference: int
    type: str  # Real, Integer, Boolean (FMI 2.0); Float64, Int32, ... (FMI 3.0)
    causality: str  # input, output, parameter, local, ...
    variability: str
    start: str | None
    scalar: bool = True


@dataclass(frozen=True)
class Description:
    path: str
    fmi_version: str  # "2.0" or "3.0"
    model_name: str
    model_identifier: str
    token: str  # FMI 2.0 guid, FMI 3.0 instantiation token
    variables: dict[str, Variable]
    model_exchange: bool

    @property
    def major(self) -> int:
        return int(self.fmi_version.split(".")[0])

    @property
    def file_name(self) -> str:
        return Path(self.path).name

    def names(self, causalities: tuple[str, ...]) -> list[str]:
        return [v.name for v in self.variables.values() if v.causality in causalities]

    def summary(self) -> str:
        """``inputs: torque; outputs: angle, velocity; parameters: damping, ...``."""
        parts = []
        for label, causalities in (("inputs", ("input",)), ("outputs", ("output",)), ("parameters", ("parameter",)), ("locals", ("local",))):
            names = self.names(causalities)
            if names:
                parts.append(f"{label}: {', '.join(names)}")
        return "; ".join(parts) or "none"


def _platform() -> tuple[str, str, str]:
    """(FMI 2.0 platform folder, FMI 3.0 platform tuple, shared library suffix) of this machine."""
    fmpy = require("fmpy", "running an FMU (fmus: in the launch file)")

    return fmpy.platform, fmpy.platform_tuple, fmpy.sharedLibraryExtension


def binary_path(fmi_major: int, model_identifier: str) -> str:
    """Where, in the archive, the binary for this platform must be."""
    plat2, plat3, ext = _platform()
    return f"binaries/{plat3 if fmi_major >= 3 else plat2}/{model_identifier}{ext}"


def describe(path: str | Path) -> Description:
    """What the FMU at ``path`` offers; a :class:`FmuError` if ardoise cannot step it."""
    p = Path(path)
    if not p.is_file():
        raise FmuError(f"{p}: no such FMU file")
    if not zipfile.is_zipfile(p):
        raise FmuError(f"{p}: not an FMU (an FMU is a zip archive with a modelDescription.xml; this file is not a zip archive)")
    with zipfile.ZipFile(p) as z:
        names = z.namelist()
    if "modelDescription.xml" not in names:
        raise FmuError(f"{p}: not an FMU (the archive has no modelDescription.xml)")
    read_model_description = require("fmpy", "running an FMU (fmus: in the launch file)").read_model_description
    try:
        md = read_model_description(str(p))
    except Exception as exc:  # noqa: BLE001 - fmpy raises plain Exceptions
        first = str(exc).strip().splitlines()
        raise FmuError(f"{p}: invalid modelDescription.xml: {' '.join(first[:3]) or type(exc).__name__}") from None
    version = str(md.fmiVersion)
    if not (version == "2.0" or version.startswith("3.")):
        raise FmuError(f"{p}: FMI {version} is not supported: ardoise steps FMI 2.0 and 3.0 co-simulation FMUs")
    if md.coSimulation is None:
        offers = [label for label, it in (("model exchange", md.modelExchange), ("scheduled execution", getattr(md, "scheduledExecution", None))) if it]
        raise FmuError(
            f"{p}: model {md.modelName!r} has no co-simulation interface (it offers {' and '.join(offers) or 'nothing'} only): "
            "ardoise steps an FMU with doStep once per tick, so it needs an FMI 2.0 or 3.0 co-simulation FMU (export it with co-simulation)"
        )
    ident = md.coSimulation.modelIdentifier
    major = 3 if version.startswith("3.") else 2
    want = binary_path(major, ident)
    if want not in names:
        have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[1]})
        sources = any(n.startswith("sources/") and n.endswith(".c") for n in names)
        raise FmuError(
            f"{p}: no binary for this platform ({sys.platform}, {want.split('/')[1]}): expected {want} in the archive; "
            f"it has binaries for: {', '.join(have) or 'none'}" + ("; it ships C sources: compile them for this platform (e.g. fmpy.util.compile_platform_binary)" if sources else "")
        )
    variables = {}
    for v in md.modelVariables:
        dims = getattr(v, "dimensions", None) or []
        variables[v.name] = Variable(
            name=v.name,
            value_reference=int(v.valueReference),
            type=str(v.type),
            causality=str(v.causality),
            variability=str(v.variability),
            start=None if v.start is None else str(v.start),
            scalar=not dims,
        )
    token = (md.guid if major == 2 else md.instantiationToken) or ""
    return Description(str(p), version, str(md.modelName), ident, token, variables, md.modelExchange is not None)


def mapping_problems(desc: Description, inputs: list[str], outputs: list[str], parameters: dict[str, Any]) -> list[tuple[tuple, str]]:
    """What is wrong with the variables a launch file names: ``[(("inputs", name), reason), ...]``."""
    problems: list[tuple[tuple, str]] = []
    where = f"{desc.file_name} (model {desc.model_name!r})"
    listing = f"its variables: {desc.summary()}"

    def check(field: str, name: str, causalities: tuple[str, ...], role: str, types: tuple[str, ...]) -> Variable | None:
        v = desc.variables.get(name)
        if v is None:
            problems.append(((field, name), f"unknown {role} {name!r} of {where}; {listing}"))
            return None
        if v.causality not in causalities:
            problems.append(((field, name), f"{name!r} is {_a(v.causality)} of {where}, not {_a(role)}; {listing}"))
            return None
        if v.type not in types or not v.scalar:
            kind = v.type if v.scalar else f"{v.type} array"
            accepted = "Real (Float64)" if types == REAL else "Real (Float64), Integer or Boolean"
            problems.append(((field, name), f"{role} {name!r} of {where} is {_a(kind)}: {_a(role)} must be a scalar {accepted}"))
            return None
        return v

    for name in inputs:
        check("inputs", name, ("input",), "input", REAL)
    for name in outputs:
        check("outputs", name, OUTPUTS, "output", REAL)
    for name, value in parameters.items():
        v = check("parameters", name, ("parameter",), "parameter", REAL + INTEGER + BOOLEAN)
        if v is None:
            continue
        if v.variability == "constant":
            problems.append((("parameters", name), f"parameter {name!r} of {where} is a constant; it cannot be set"))
        elif v.type in BOOLEAN and not isinstance(value, bool):
            problems.append((("parameters", name), f"parameter {name!r} of {where} is a Boolean: expected true or false, got {value!r}"))
        elif v.type in INTEGER and (isinstance(value, bool) or not isinstance(value, int)):
            problems.append((("parameters", name), f"parameter {name!r} of {where} is an {v.type}: expected an integer, got {value!r}"))
        elif v.type in REAL and (isinstance(value, bool) or not isinstance(value, (int, float))):
            problems.append((("parameters", name), f"parameter {name!r} of {where} is a {v.type}: expected a number, got {value!r}"))
    return problems


def _a(word: str) -> str:
    return f"{'an' if word[:1].lower() in 'aeiou' else 'a'} {word}"


class Slave:
    """One co-simulation instance of an FMU in this process, initialised at t = 0.

    The FMU is extracted into a new folder under ``unzip_dir`` (default: the system's
    temporary folder), removed by :meth:`close`."""

    def __init__(
        self,
        desc: Description,
        instance_name: str,
        inputs: list[str],
        outputs: list[str],
        parameters: dict[str, Any],
        step_s: float,
        substeps: int = 1,
        unzip_dir: str | Path | None = None,
    ) -> None:
        problems = mapping_problems(desc, inputs, outputs, parameters)
        if problems:
            raise FmuError(problems[0][1])
        fmpy = require("fmpy", "running an FMU (fmus: in the launch file)")

        self.desc, self.step_s, self.substeps = desc, float(step_s), int(substeps)
        self.instance_name = instance_name
        self._last_message = ""
        self._time = 0.0
        self._dir = fmpy.extract(desc.path, unzipdir=tempfile.mkdtemp(prefix="ardoise-fmu-", dir=unzip_dir))
        self.fmu: Any = None
        try:
            self._open(instance_name, inputs, outputs, parameters)
        except BaseException:
            self.close()
            raise

    def _log(self, status: int, message: bytes | str) -> None:
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        label = _LABELS[status] if 0 <= status < len(_LABELS) else str(status)
        if status >= 1:
            self._last_message = text.strip()
        print(f"fmu {self.instance_name} [{label}] {text}", file=sys.stderr, flush=True)

    def _open(self, instance_name: str, inputs: list[str], outputs: list[str], parameters: dict[str, Any]) -> None:
        d = self.desc
        kwargs = {"guid": d.token, "unzipDirectory": self._dir, "modelIdentifier": d.model_identifier, "instanceName": instance_name}
        if d.major == 2:
            from fmpy import calloc, fmi2, free  # optional (the fmu extra): only a run with FMUs needs fmpy

            self.fmu = self._call("loading the binary", lambda: fmi2.FMU2Slave(**kwargs))
            cb = fmi2.fmi2CallbackFunctions()
            cb.logger = fmi2.fmi2CallbackLoggerTYPE(lambda c, name, status, cat, msg: self._log(status, msg))
            cb.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(free)
            try:
                from fmpy.logging import addLoggerProxy  # optional (the fmu extra): only a run with FMUs needs fmpy

                addLoggerProxy(byref(cb))  # formats the FMU's printf-style messages
            except Exception:  # noqa: BLE001 - messages then arrive unformatted
                pass
            self._callbacks = cb  # kept alive as long as the instance
            self._call("fmi2Instantiate", lambda: self.fmu.instantiate(callbacks=cb))
            self._call("fmi2SetupExperiment", lambda: self.fmu.setupExperiment(startTime=0.0))
            self._set_parameters(parameters)
            self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
            self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)
        else:
            from fmpy import fmi3  # optional (the fmu extra): only a run with FMUs needs fmpy

            self.fmu = self._call("loading the binary", lambda: fmi3.FMU3Slave(**kwargs))
            self._call("fmi3InstantiateCoSimulation", lambda: self.fmu.instantiate(logMessage=lambda env, status, cat, msg: self._log(status, msg)))
            self._set_parameters(parameters)
            self._call("fmi3EnterInitializationMode", lambda: self.fmu.enterInitializationMode(startTime=0.0))
            self._call("fmi3ExitInitializationMode", self.fmu.exitInitializationMode)
        real = "setReal" if d.major == 2 else "setFloat64"
        self._set_inputs = getattr(self.fmu, real)
        self._get_outputs = getattr(self.fmu, "getReal" if d.major == 2 else "getFloat64")
        self._in_vr = [d.variables[n].value_reference for n in inputs]
        self._out_vr = [d.variables[n].value_reference for n in outputs]

    def _set_parameters(self, parameters: dict[str, Any]) -> None:
        for name, value in parameters.items():
            v = self.desc.variables[name]
            kind = "Real" if (self.desc.major == 2 and v.type == "Real") else v.type
            setter = getattr(self.fmu, f"set{kind}")
            cast = bool if v.type in BOOLEAN else (int if v.type in INTEGER else float)
            x = cast(value)
            self._call(f"setting parameter {name} = {value!r}", lambda f=setter, vr=v.value_reference, x=x: f([vr], [x]))

    def _call(self, what: str, fn: Any) -> Any:
        """Call into the FMU; a failure becomes a :class:`FmuError` with the FMU's last message."""
        self._last_message = ""
        try:
            return fn()
        except Exception as exc:  # noqa: BLE001 - fmpy raises FMICallException and plain Exceptions
            status = getattr(exc, "status", None)
            fname = getattr(exc, "function", None)
            if status is not None and fname:
                label = _LABELS[status] if 0 <= status < len(_LABELS) else f"status {status}"
                text = f"{fname} returned {label}"
            else:
                text = f"{what} failed: {exc}"
            raise FmuError(text + (f" (the FMU said: {self._last_message})" if self._last_message else "")) from None

    def outputs(self) -> list[float]:
        """The outputs now."""
        return self._call("reading the outputs", lambda: self._get_outputs(self._out_vr))

    def step(self, tick: int, inputs: list[float | None]) -> list[float]:
        """Set the inputs (``None``: leave as is), advance from tick ``tick`` to ``tick + 1``, read the outputs."""
        if inputs:
            vrs = [vr for vr, x in zip(self._in_vr, inputs) if x is not None]
            if vrs:
                values = [x for x in inputs if x is not None]
                self._call("setting the inputs", lambda: self._set_inputs(vrs, values))
        h, n = self.step_s, self.substeps
        for j in range(n):
            t = (tick * n + j) * h
            self._time = t
            try:
                result = self._call("doStep", lambda t=t: self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h))
            except FmuError as exc:
                raise FmuError(f"doStep from t = {t!r} s (tick {tick}): {exc}") from None
            if self.desc.major >= 3 and result and result[1]:
                raise FmuError(f"doStep from t = {t!r} s (tick {tick}): the FMU asked to terminate the simulation" + (f" (the FMU said: {self._last_message})" if self._last_message else ""))
        return self.outputs()

    def close(self) -> None:
        """Terminate and free the instance, remove the extracted files; never raises."""
        fmu, self.fmu = self.fmu, None
        if fmu is not None and getattr(fmu, "component", None):
            for call in (fmu.terminate, fmu.freeInstance):
                try:
                    call()
                except Exception:  # noqa: BLE001 - an FMU in error may refuse to terminate
                    pass
        shutil.rmtree(self._dir, ignore_errors=True)
