"""Every number and name entering a run is checked at the boundary (core/spec/limits.py).

::

    launch.yaml ──launch.load──▶ SpecError "file:line: field `x`: must be ..., got ..."
    ardoise launch/run/control --flag ──argparse──▶ "argument --flag: expected ..., got '...'"
    control/request ──apply_request──▶ the state, or the reason it was refused
"""

from __future__ import annotations

import math
import tempfile
import textwrap
from pathlib import Path

import msgspec
import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from ardoise.bus import messages as m
from ardoise.errors import SpecError
from ardoise.launch.load import load as load_launch
from ardoise.sim.tick import apply_request
from ardoise.spec import launch, limits
from ardoise.spec import loader as specfile

SCENE = """\
name: ball
leader: ball
bodies:
  - {name: ball, shape: {type: sphere, radius: 0.1}, position: [1.0, 0.0, 0.0], static: false}
target: {position: [2.0, 0.0, 0.0]}
"""
TRACK = "time_s,tx,ty,tz,rx,ry,rz\n0.0,0.5,0,0,0,0,0\n"
LAUNCH = """\
run: ball
tick_hz: 50
scene: scene.yaml
agents:
  - {name: repulsion, kind: repulsion}
  - {name: attraction, kind: attraction, rate: 3, params: {gain: 0.5}}
devices:
  - {name: pad, kind: track, file: pad.csv}
"""
# lines: 2 tick_hz, 5 agents[0], 6 agents[1], 8 devices[0]


def folder_with(tmp: Path) -> Path:
    (tmp / "scene.yaml").write_text(SCENE)
    (tmp / "pad.csv").write_text(TRACK)
    return tmp


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    return folder_with(tmp_path)


def error_of(folder: Path, text: str) -> str:
    path = folder / "launch.yaml"
    path.write_text(textwrap.dedent(text))
    with pytest.raises(SpecError) as info:
        load_launch(path, run_id="r")
    return str(info.value).removeprefix(f"{path}:")


# --- the launch file's numbers -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("new", "expected"),
    [
        ("tick_hz: .nan", "2: field `tick_hz`: must be a finite number, got nan"),
        ("tick_hz: .inf", "2: field `tick_hz`: must be a finite number, got inf"),
        ("tick_hz: -.inf", "2: field `tick_hz`: must be a finite number, got -inf"),
        ("tick_hz: 1.0e+309", "2: field `tick_hz`: must be a finite number, got inf"),
        ("tick_hz: 200000", "2: field `tick_hz`: must be <= 100000 [Hz], got 200000.0"),
        ("tick_hz: 1e309", "2: field `tick_hz`: Expected `float`, got `str` '1e309' (YAML reads an exponent without a '.' as text: write e.g. 1.0e3 for 1000)"),
        ("tick_hz: 50\nmax_ticks: -1", "3: field `max_ticks`: must be >= 1, got -1"),
        ("tick_hz: 50\nmax_ticks: 10000000000000", "3: field `max_ticks`: must be <= 1000000000000, got 10000000000000"),
        ("tick_hz: 50\nmax_ticks: 1.5", "3: field `max_ticks`: Expected `int`, got `float`"),
        ("tick_hz: 50\ndelta_pos: 1.5", "3: field `delta_pos`: must be <= 1 [m], got 1.5"),
        ("tick_hz: 50\ndelta_pos: 0", "3: field `delta_pos`: must be > 0, got 0.0"),
        ("tick_hz: 50\ndelta_or: 3.2", "3: field `delta_or`: must be <= π = 3.14159 [rad], got 3.2"),
        ("tick_hz: 50\ndelta_or: .nan", "3: field `delta_or`: must be a finite number, got nan"),
        ("tick_hz: 50\ndeadline_s: 0", "3: field `deadline_s`: must be > 0, got 0.0"),
        ("tick_hz: 50\ndeadline_s: 1.0e+100", "3: field `deadline_s`: must be <= 86400 [s], got 1e+100"),
        ("tick_hz: 50\nstall_timeout_s: -1", "3: field `stall_timeout_s`: must be >= 0 (0: never), got -1.0"),
        ("tick_hz: 50\nstall_timeout_s: .inf", "3: field `stall_timeout_s`: must be a finite number, got inf"),
        ("tick_hz: 50\nseed: 9223372036854775808", "3: field `seed`: must be an integer <= 9223372036854775807 (0: the scene's start as written), got 9223372036854775808"),
    ],
)
def test_top_level_numbers(folder: Path, new: str, expected: str) -> None:
    """Non-finite, non-positive and too large values are refused at their line, saying the bound and the value."""
    assert error_of(folder, LAUNCH.replace("tick_hz: 50", new)) == expected


def test_limits_hold_at_their_bounds(folder: Path) -> None:
    """The bounds themselves are allowed: 100 kHz, Δ_pos 1 m, Δ_or π, stall_timeout_s 0 (never)."""
    text = LAUNCH.replace("tick_hz: 50", f"tick_hz: 100000\ndelta_pos: 1\ndelta_or: {math.pi!r}\nstall_timeout_s: 0\nmax_ticks: 1000000000000")
    (folder / "launch.yaml").write_text(text)
    s = load_launch(folder / "launch.yaml", run_id="r").spec
    assert (s.tick_hz, s.delta_pos, s.delta_or, s.stall_timeout_s, s.max_ticks) == (100000.0, 1.0, math.pi, 0.0, 10**12)


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("rate: 3", "rate: 2000000", "6: field `agents[1].rate`: must be an integer <= 1000000 (a period in ticks), got 2000000"),
        ("rate: 3", "rate: 3, max_restarts: -1", "6: field `agents[1].max_restarts`: must be an integer >= 0, got -1"),
        ("gain: 0.5", "gain: .nan", "6: field `agents[1].params.gain`: must be a finite number, got nan"),
        ("gain: 0.5", "gain: [1.0, -.inf]", "6: field `agents[1].params.gain[1]`: must be a finite number, got -inf"),
        ("file: pad.csv}", "file: pad.csv, max_restarts: 5000}", "8: field `devices[0].max_restarts`: must be an integer <= 1000, got 5000"),
        ("file: pad.csv}", "file: pad.csv, port: 0}", "8: field `devices[0].port`: must be a port >= 1, got 0"),
        ("file: pad.csv}", "file: pad.csv, port: 70000}", "8: field `devices[0].port`: must be a port <= 65535, got 70000"),
        ("file: pad.csv}", "file: pad.csv, shaping: {dead_zone: 1.0}}", "8: field `devices[0].shaping.dead_zone`: must be < 1, got 1.0"),
        ("file: pad.csv}", "file: pad.csv, shaping: {full_scale: 0}}", "8: field `devices[0].shaping.full_scale`: must be > 0, got 0.0"),
        ("file: pad.csv}", "file: pad.csv, shaping: {sensitivity: .inf}}", "8: field `devices[0].shaping.sensitivity`: must be a finite number, got inf"),
        ("file: pad.csv}", "file: pad.csv, shaping: {sensitivity: [1, 1, 1]}}", "8: field `devices[0].shaping`: sensitivity must be one number or a list of 6 (x y z rx ry rz), got 3 values"),
        ("file: pad.csv}", "file: pad.csv, buttons: {0: 'delta_pos:5'}}", "8: field `devices[0].buttons`: button 0: delta_pos must be <= 1 [m], got 5.0"),
        ("file: pad.csv}", "file: pad.csv, buttons: {1: 'delta_or:7'}}", "8: field `devices[0].buttons`: button 1: delta_or must be <= π = 3.14159 [rad], got 7.0"),
        ("file: pad.csv}", "file: pad.csv, buttons: {2: 'rate:attraction:1.5'}}", "8: field `devices[0].buttons`: button 2: rate must be an integer >= 1 and <= 1000000 (a period in ticks), got 1.5"),
        ("file: pad.csv}", "file: pad.csv, buttons: {3: 'pause:nobody'}}", "8: field `devices[0].buttons`: button 3: unknown agent 'nobody'; agents: repulsion, attraction"),
        ("file: pad.csv}", "file: pad.csv, buttons: {0: 'delta_pos:nan'}}", "8: field `devices[0].buttons`: button 0: bad value 'nan' in 'delta_pos:nan'; expected a finite number > 0 [m]"),
    ],
)
def test_agent_and_device_numbers(folder: Path, old: str, new: str, expected: str) -> None:
    """An agent's and a device's numbers (rate, restarts, params, port, shaping, button values) are checked on load."""
    assert error_of(folder, LAUNCH.replace(old, new)) == expected


# --- names ---------------------------------------------------------------------------------------------

RESERVED = "reserved names: sim, recorder, launcher, view, player, panel, control-cli, cli, operator-tools, launcher-<host>, router-<host>"


@pytest.mark.parametrize("name", ["sim", "recorder", "launcher", "view", "player", "panel", "control-cli", "cli", "operator-tools", "launcher-a", "router-b"])
def test_reserved_names_are_refused(folder: Path, name: str) -> None:
    """A built-in process's name cannot name an agent or a device; the message lists the reserved names."""
    assert error_of(folder, LAUNCH.replace("name: repulsion", f"name: {name}")) == (f"5: field `agents[0].name`: {name!r} is reserved for a built-in process; {RESERVED}")
    assert error_of(folder, LAUNCH.replace("name: pad", f"name: {name}")) == (f"8: field `devices[0].name`: {name!r} is reserved for a built-in process; {RESERVED}")


@pytest.mark.parametrize(
    ("written", "shown"),
    [
        ("a/b", "'a/b'"),
        ("'a*'", "'a*'"),
        ("$x", "'$x'"),
        ("a@b", "'a@b'"),
        ("a#b", "'a#b'"),
        ("'a?'", "'a?'"),
        ("a b", "'a b'"),
        ('"a\\tb"', "'a\\tb'"),
        ("''", "''"),
        ("é", "'é'"),
    ],
)
def test_names_are_one_key_segment(folder: Path, written: str, shown: str) -> None:
    """'/', '*', '$', '@', '#', '?', whitespace, an empty or a non-ASCII name are refused."""
    assert error_of(folder, LAUNCH.replace("name: pad", f"name: {written}")) == (f"8: field `devices[0].name`: must be letters, digits, '-' or '_', got {shown}")


def test_names_are_unique_across_agents_and_devices(folder: Path) -> None:
    """A device cannot take an agent's name, nor another device's."""
    assert error_of(folder, LAUNCH.replace("name: pad", "name: attraction")) == (
        "8: field `devices[0].name`: device name 'attraction' is taken by agents[1]: agents and devices share one namespace on the bus"
    )
    two = LAUNCH + "  - {name: pad, kind: track, file: pad.csv}\n"
    assert error_of(folder, two) == "9: field `devices[1].name`: duplicate device name 'pad' (first at devices[0])"


# --- fmus and physics (checked before any file is read) ------------------------------------------------

FMU = "scene: scene.yaml\ntick_hz: 100\nfmus:\n  - {name: joint, file: joint.fmu, outputs: [angle], %s}\n"


@pytest.mark.parametrize(
    ("fields", "expected"),
    [
        ("step_s: .nan", "4: field `fmus[0].step_s`: must be a finite number, got nan"),
        ("step_s: -0.01", "4: field `fmus[0].step_s`: must be > 0, got -0.01"),
        ("step_s: 1.0e-8", "4: field `fmus[0].step_s`: expected at most 100000 steps per tick, got 1000000 (1/100 s in steps of 1e-08 s)"),
        ("timeout_s: .inf", "4: field `fmus[0].timeout_s`: must be a finite number, got inf"),
        ("timeout_s: 0", "4: field `fmus[0].timeout_s`: must be > 0, got 0.0"),
        ("timeout_s: 7200", "4: field `fmus[0].timeout_s`: must be <= 3600 [s], got 7200.0"),
        ("parameters: {k: .nan}", "4: field `fmus[0].parameters.k`: must be a finite number, got nan"),
    ],
)
def test_fmu_numbers(folder: Path, fields: str, expected: str) -> None:
    """An FMU's step, timeout and parameters are finite and in range."""
    assert error_of(folder, FMU % fields) == expected


PHYSICS = """\
scene: scene.yaml
tick_hz: 100
devices:
  - {name: mocap, kind: bvh, file: gesture.bvh}
physics:
  device: mocap
  control_points:
    - {frame: right_hand, point: right_hand}
  %s
"""


@pytest.mark.parametrize(
    ("section", "expected"),
    [
        ("dt_s: 1.0e-9", "9: field `physics.dt_s`: expected at most 100000 steps per tick, got 1e+07 (1/100 s in steps of 1e-09 s)"),
        ("scale: .nan", "9: field `physics.scale`: must be a finite number, got nan"),
        ("posture: {right_elbow_Z: .inf}", "9: field `physics.posture.right_elbow_Z`: must be a finite number, got inf"),
        ("tools: [{name: t, hand: right_hand, length_m: 1.0e+400}]", "9: field `physics.tools[0].length_m`: must be a finite number, got inf"),
        ("guides: [{name: g, kind: prismatic, frame: right_hand, axis: [0, 0, 0]}]", "9: field `physics.guides[0].axis`: expected a direction (not the zero vector), got [0.0, 0.0, 0.0]"),
        ("guides: [{name: g, kind: orientation, frame: right_hand, spot: [0, 0, 1], stiffness: -1}]", "9: field `physics.guides[0].stiffness`: expected finite numbers >= 0, got -1.0"),
        ("contacts: {margin_m: .inf}", "9: field `physics.contacts.margin_m`: must be a finite number, got inf"),
        ("feasibility: {tolerance_deg: .nan}", "9: field `physics.feasibility.tolerance_deg`: must be a finite number, got nan"),
    ],
)
def test_physics_numbers(folder: Path, section: str, expected: str) -> None:
    """The physics section's numbers are finite (tolerance_deg may be .inf: position only)."""
    assert error_of(folder, PHYSICS % section) == expected


def test_physics_tolerance_deg_may_be_inf(folder: Path) -> None:
    """.inf is the one infinity a launch file may write: the feasibility check then ignores orientation."""
    message = error_of(folder, PHYSICS % "feasibility: {tolerance_deg: .inf}")
    assert "field `physics" not in message  # refused later, for the files this test does not write: not for the .inf


def test_specfile_finite_is_opt_in() -> None:
    """specfile.convert checks finiteness only when asked (scenes do their own checks), with allowed paths."""

    class Doc(msgspec.Struct):
        a: float = 0.0
        b: float = 0.0

    data, lines = specfile.parse_yaml("a: .inf\nb: 1.0\n", "d.yaml")
    assert specfile.convert(data, Doc, "d.yaml", lines).a == math.inf
    assert specfile.convert(data, Doc, "d.yaml", lines, finite=True, allow_inf=[("a",)]).a == math.inf
    with pytest.raises(SpecError, match=r"^d.yaml:1: field `a`: must be a finite number, got inf$"):
        specfile.convert(data, Doc, "d.yaml", lines, finite=True)
    data, lines = specfile.parse_yaml("a: 1.0\nb: .nan\n", "d.yaml")
    with pytest.raises(SpecError, match=r"^d.yaml:2: field `b`: must be a finite number, got nan$"):
        specfile.convert(data, Doc, "d.yaml", lines, finite=True, allow_inf=[("b",)])  # NaN never


# --- live control requests ---------------------------------------------------------------------------


def state() -> m.ControlState:
    return m.ControlState(tick=0, delta_pos=0.01, delta_or=0.02, agents={"a": m.AgentControl(rate=1)})


@pytest.mark.parametrize(
    ("fields", "refusal"),
    [
        ({"delta_pos": 1e308, "delta_or": 1e308}, "delta_pos must be <= 1 [m], got 1e+308"),
        ({"delta_pos": 1.0000001}, "delta_pos must be <= 1 [m], got 1.0000001"),
        ({"delta_or": 4.0}, "delta_or must be <= π = 3.14159 [rad], got 4.0"),
        ({"agent": "a", "rate": 10**7}, "rate must be an integer <= 1000000 (a period in ticks), got 10000000"),
        ({"agent": "a", "rate": 2.5}, "rate must be an integer >= 1 and <= 1000000 (a period in ticks), got 2.5"),
        ({"agent": "zed", "paused": True}, "unknown agent 'zed'; agents: a"),
    ],
)
def test_control_requests_out_of_range_are_refused(fields: dict, refusal: str) -> None:
    """Δ beyond the launch file's range, a rate past its bound or not an integer, an unknown agent: refused, state kept."""
    before = state()
    after, reason = apply_request(before, m.ControlRequest(tick=0, sender="cli", **fields), tick=1)
    assert after is before and reason == refusal


def test_control_requests_at_the_bounds_are_applied() -> None:
    """Δ_pos 1 m, Δ_or π and the largest rate are applied."""
    req = m.ControlRequest(tick=0, sender="cli", agent="a", rate=limits.RATE.hi, delta_pos=1.0, delta_or=math.pi)
    after, reason = apply_request(state(), req, tick=1)
    assert reason == "" and (after.delta_pos, after.delta_or, after.agents["a"].rate) == (1.0, math.pi, 1_000_000)


# --- the command line --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (["launch", "x.yaml", "--max-ticks", "-1"], "ardoise launch: error: argument --max-ticks: expected an integer >= 1 and <= 1000000000000, got '-1'"),
        (["run", "trap", "--max-ticks", "0"], "ardoise run: error: argument --max-ticks: expected an integer >= 1 and <= 1000000000000, got '0'"),
        (["run", "trap", "--max-ticks", "1e3"], "ardoise run: error: argument --max-ticks: expected an integer >= 1 and <= 1000000000000, got '1e3'"),
        (["run", "trap", "--seed", "-1"], "ardoise run: error: argument --seed: expected an integer >= 0, got -1"),
        (["run", "trap", "--seed", "x"], "ardoise run: error: argument --seed: expected an integer >= 0, got 'x'"),
        (["control", "--run", "r", "--connect", "c", "--delta-pos", "1e308"], "ardoise control: error: argument --delta-pos: expected a finite number > 0 and <= 1 [m], got '1e308'"),
        (["control", "--run", "r", "--connect", "c", "--delta-or", "nan"], "ardoise control: error: argument --delta-or: expected a finite number > 0 and <= π = 3.14159 [rad], got 'nan'"),
        (["control", "--run", "r", "--connect", "c", "--agent", "a", "--rate", "0"], "ardoise control: error: argument --rate: expected an integer >= 1 and <= 1000000 (a period in ticks), got '0'"),
        (["replay", "f.mcap", "--play", "--speed", "inf"], "ardoise replay: error: argument --speed: expected a finite number >= 0 and <= 1000000 (0: as fast as possible), got 'inf'"),
        (["replay", "f.mcap", "--verify", "--times", "0"], "ardoise replay: error: argument --times: expected an integer >= 1 and <= 10000, got '0'"),
        (["report", "f.mcap", "--fov", "-5"], "ardoise report: error: argument --fov: expected a finite number > 0 and <= 180 [deg], got '-5'"),
        (["certs", "l.yaml", "--days", "0"], "ardoise certs: error: argument --days: expected an integer >= 1 and <= 36500, got '0'"),
        (["view", "--hz", "-1"], "ardoise view: error: argument --hz: expected a finite number >= 0 and <= 10000 (0: every update), got '-1'"),
        (["view", "--port", "99999"], "ardoise view: error: argument --port: expected an integer >= 1 and <= 65535, got '99999'"),
    ],
)
def test_numeric_flags_are_refused_on_one_line(argv: list[str], line: str, capsys: pytest.CaptureFixture[str]) -> None:
    """A numeric flag out of range exits 2 with one error line saying what was expected and what arrived."""
    from ardoise.cli import build_parser

    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(argv)
    assert info.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1] == line


def test_numeric_flags_in_range_parse() -> None:
    from ardoise.cli import build_parser

    args = build_parser().parse_args(["control", "--run", "r", "--connect", "c", "--agent", "a", "--rate", "9", "--delta-pos", "0.5", "--delta-or", "3.14"])
    assert (args.rate, args.delta_pos, args.delta_or) == (9, 0.5, 3.14)
    assert build_parser().parse_args(["run", "trap", "--max-ticks", "7", "--seed", "0"]).max_ticks == 7


# --- property: whatever is written, the loader accepts it in range or names the field ------------------

# The ranges as this test reads the issue: (low, high, low open, high open, integer).
TABLE = {
    "tick_hz": (0, 100_000, True, False, False),
    "max_ticks": (1, 10**12, False, False, True),
    "delta_pos": (0, 1.0, True, False, False),
    "delta_or": (0, math.pi, True, False, False),
    "deadline_s": (0, 86_400, True, False, False),
    "stall_timeout_s": (0, 86_400, False, False, False),
    "seed": (0, 2**63 - 1, False, False, True),
    "agents[0].rate": (1, 1_000_000, False, False, True),
    "agents[0].max_restarts": (0, 1000, False, False, True),
    "devices[0].port": (1, 65_535, False, False, True),
    "devices[0].shaping.dead_zone": (0, 1, False, True, False),
    "devices[0].shaping.full_scale": (0, 1e9, True, False, False),
    "agents[0].params.gain": None,  # a parameter: any number (finite), text, bool, null or list of them
}


def allowed(field: str, value: object) -> bool:
    if TABLE[field] is None:
        items = value if isinstance(value, list) else [value]
        return not any(isinstance(v, float) and not math.isfinite(v) for v in items)
    lo, hi, lo_open, hi_open, integer = TABLE[field]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    if integer and not isinstance(value, int):
        return False
    if not math.isfinite(value):
        return False
    return (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)


def as_float(field: str, v: object) -> object:
    """A float field takes an int as that float (an integer field takes no float)."""
    spec = TABLE[field]
    if spec is not None and not spec[4] and isinstance(v, int) and not isinstance(v, bool):
        return float(v) if abs(v) < 2**1000 else math.inf
    return v


def yaml_text(x: float | int) -> str:
    """How a launch file writes ``x`` so that YAML reads a number (YAML 1.1 wants '.' and a signed exponent)."""
    if isinstance(x, int):
        return str(x)
    if math.isnan(x):
        return ".nan"
    if math.isinf(x):
        return ".inf" if x > 0 else "-.inf"
    text = repr(x)
    mantissa, e, exp = text.partition("e")
    return (mantissa if "." in mantissa else mantissa + ".0") + (e + exp if e else "")


def values_near(field: str) -> st.SearchStrategy[str]:
    lo, hi, *_ = TABLE[field] or (-10, 10)
    edges = [v for v in (lo, hi) if math.isfinite(v)]
    numbers = st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(min_value=-(2**70), max_value=2**70),
        st.sampled_from(edges + [e + d for e in edges for d in (-1, -1e-9, 1e-9, 1)] + [0, -0.0, 1e308, -1e308, 1e-308]),
        st.floats(min_value=min(edges) - 1, max_value=max(edges) + 1) if len(edges) == 2 else st.floats(-10, 10),
    )
    texts = st.sampled_from(["1e309", "1e3", "1_000", "0x10", "true", "null", "'5'", "[1]"])
    return st.one_of(numbers.map(yaml_text), texts)


def set_field(text: str, field: str, value: str) -> str:
    top = {"tick_hz", "max_ticks", "delta_pos", "delta_or", "deadline_s", "stall_timeout_s", "seed"}
    if field in top:
        return text + f"{field}: {value}\n"
    return text.replace(f"%{field}%", value)


BASE = """\
run: ball
scene: scene.yaml
agents:
  - name: repulsion
    kind: repulsion
    rate: %agents[0].rate%
    max_restarts: %agents[0].max_restarts%
    params: {gain: %agents[0].params.gain%}
devices:
  - name: pad
    kind: natnet
    port: %devices[0].port%
    shaping: {dead_zone: %devices[0].shaping.dead_zone%, full_scale: %devices[0].shaping.full_scale%}
"""
DEFAULTS = {
    "agents[0].rate": "1",
    "agents[0].max_restarts": "3",
    "agents[0].params.gain": "1.0",
    "devices[0].port": "1511",
    "devices[0].shaping.dead_zone": "0.05",
    "devices[0].shaping.full_scale": "350.0",
}


def value_of(spec: launch.LaunchSpec, field: str) -> object:
    obj: object = spec
    for part in field.replace("[0]", ".0").split("."):
        obj = obj[int(part)] if part.isdigit() else (obj[part] if isinstance(obj, dict) else getattr(obj, part))  # type: ignore[index]
    return obj


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sets(st.sampled_from(sorted(TABLE)), min_size=1, max_size=4), st.data())
def test_the_loader_accepts_in_range_values_or_names_the_field(picked: set[str], data: st.DataObject) -> None:
    """Random values (non-finite, negative, huge, YAML oddities) in a launch file: either it loads and every value
    is finite and in the table's range, or a SpecError names one of the fields that the table refuses."""
    values = {field: data.draw(values_near(field), label=field) for field in sorted(picked)}
    text = BASE
    for field, value in values.items():
        text = set_field(text, field, value)
    for field, value in DEFAULTS.items():
        text = text.replace(f"%{field}%", value)
    parsed = {field: yaml.safe_load(f"v: {value}")["v"] for field, value in values.items()}
    # a float field takes an int as a float; an integer field takes no float
    bad = {f for f, v in parsed.items() if not allowed(f, as_float(f, v))}
    with tempfile.TemporaryDirectory() as tmp:
        folder = folder_with(Path(tmp))
        path = folder / "launch.yaml"
        path.write_text(text)
        try:
            spec = load_launch(path, run_id="r").spec
        except SpecError as exc:
            assert bad, f"refused values the table allows: {exc}"
            assert any(f"field `{f}`" in str(exc) for f in bad), f"{exc} names none of {sorted(bad)}"
            assert str(exc).startswith(f"{path}:")
            event("refused")
            return
    event("accepted")
    assert not bad, f"accepted {sorted(bad)} = {[parsed[f] for f in sorted(bad)]}"
    for field in values:
        got = value_of(spec, field)
        assert allowed(field, got) and got == parsed[field], (field, got)
        if TABLE[field] is not None:
            assert isinstance(got, (int, float)) and math.isfinite(got)
