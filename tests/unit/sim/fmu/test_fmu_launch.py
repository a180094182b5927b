"""The ``fmus`` section of a launch file (core/spec/launch.py, sim/fmu/checks.py): errors name field and line."""

from __future__ import annotations

import shutil
import textwrap
from pathlib import Path

import pytest

from ardoise.errors import SpecError
from ardoise.launch.load import load as load_launch
from ardoise.spec import launch as launchfile

SCENE = """
name: box
leader: body
bodies:
  - {name: body, shape: {type: sphere, radius: 0.1}, position: [0.0, 0.0, 0.0], static: false}
target: {position: [1.0, 0.0, 0.0]}
"""


def write(folder: Path, fmu_lines: str, fmu: Path | None = None) -> Path:
    """A launch file whose ``fmus`` entry starts on line 4 (``- name: joint``)."""
    (folder / "scene.yaml").write_text(SCENE)
    if fmu is not None:
        shutil.copy(fmu, folder / "joint.fmu")
    path = folder / "launch.yaml"
    path.write_text("scene: scene.yaml\ntick_hz: 100\nfmus:\n  - name: joint\n" + textwrap.indent(textwrap.dedent(fmu_lines), "    "))
    return path


def error_of(path: Path) -> str:
    with pytest.raises(SpecError) as info:
        load_launch(path)
    return str(info.value)


def test_a_valid_entry_loads_with_its_file_made_absolute(tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    """A correct entry loads; its file is absolute, its defaults filled in, and it survives the launch JSON."""
    path = write(
        tmp_path,
        """\
        file: joint.fmu
        inputs: {torque: "input/knob.sample.translation[0]"}
        outputs: [angle, velocity]
        parameters: {damping: 1, inertia: 0.2, substeps: 2}
        """,
        test_fmus["fmi2"],
    )
    launch = load_launch(path)
    (f,) = launch.spec.fmus
    assert f.file == str(tmp_path / "joint.fmu") and f.step_s is None and f.timeout_s == 10.0
    assert f.parameters == {"damping": 1, "inertia": 0.2, "substeps": 2}
    assert launchfile.from_json(launchfile.to_json(launch)) == launch


def test_unknown_input_names_the_line_and_lists_the_variables(tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    """An FMU input that does not exist: the file, the line of the entry, the field, the FMU's variables."""
    path = write(
        tmp_path,
        """\
        file: joint.fmu
        inputs:
          torq: "input/knob.sample.translation[0]"
        outputs: [angle]
        """,
        test_fmus["fmi2"],
    )
    assert error_of(path) == (
        f"{path}:7: field `fmus[0].inputs.torq`: unknown input 'torq' of joint.fmu (model 'damped_joint'); "
        "its variables: inputs: torque; outputs: angle, velocity; parameters: inertia, damping, fail_at, crash_at, substeps"
    )


def test_unknown_output_and_parameter_name_their_field(tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    """Outputs point at the list item, parameters at the mapping key."""
    path = write(tmp_path, "file: joint.fmu\noutputs: [angle, speed]\n", test_fmus["fmi2"])
    assert error_of(path).startswith(f"{path}:6: field `fmus[0].outputs[1]`: unknown output 'speed' of joint.fmu")
    path = write(tmp_path, "file: joint.fmu\noutputs: [angle]\nparameters:\n  friction: 0.1\n", test_fmus["fmi2"])
    assert error_of(path).startswith(f"{path}:8: field `fmus[0].parameters.friction`: unknown parameter 'friction' of joint.fmu")


@pytest.mark.parametrize(
    "variant, message",
    [
        ("model_exchange", "has no co-simulation interface (it offers model exchange only)"),
        ("win64_only", "no binary for this platform"),
    ],
)
def test_unusable_fmu_is_refused_at_load(tmp_path: Path, test_fmus: dict[str, Path], variant: str, message: str) -> None:
    """A model-exchange-only FMU, or one without a binary for this platform, is refused on the `file` line."""
    path = write(tmp_path, "file: joint.fmu\noutputs: [angle]\n", test_fmus[variant])
    text = error_of(path)
    assert text.startswith(f"{path}:5: field `fmus[0].file`: {tmp_path / 'joint.fmu'}: ")
    assert message in text


def test_missing_and_non_fmu_files_are_refused(tmp_path: Path) -> None:
    """No such file, or a file that is not an FMU, on the `file` line."""
    path = write(tmp_path, "file: nope.fmu\noutputs: [angle]\n")
    assert error_of(path) == f"{path}:5: field `fmus[0].file`: {tmp_path / 'nope.fmu'}: no such FMU file"
    (tmp_path / "joint.fmu").write_text("<fmiModelDescription/>")
    path = write(tmp_path, "file: joint.fmu\noutputs: [angle]\n")
    assert "not an FMU (an FMU is a zip archive" in error_of(path)


@pytest.mark.parametrize(
    "lines, where, message",
    [
        ('file: joint.fmu\ninputs: {torque: "input/knob.sample.translation[4]"}\noutputs: [angle]\n', "6: field `fmus[0].inputs.torque`", "index [4] is out of range"),
        ('file: joint.fmu\ninputs: {torque: "tick.due"}\noutputs: [angle]\n', "6: field `fmus[0].inputs.torque`", "'tick' is not a blackboard key"),
        ("file: joint.fmu\nstep_s: 0.003\noutputs: [angle]\n", "6: field `fmus[0].step_s`", "must divide the tick period"),
        ("file: joint.fmu\n", "4: field `fmus[0].outputs`", "name at least one FMU variable to publish on plant/joint"),
        ("file: joint.fmu\noutputs: [angle]\ntimeout_s: 0\n", "7: field `fmus[0].timeout_s`", "must be > 0"),
        ("file: joint.fmu\noutputs: [angle]\nwhatever: 1\n", "7: field `fmus[0].whatever`", "unknown field `whatever`"),
    ],
)
def test_entry_errors_name_field_and_line(tmp_path: Path, test_fmus: dict[str, Path], lines: str, where: str, message: str) -> None:
    """Bad sources, a step that does not divide the tick, no outputs, a bad timeout, an unknown field."""
    path = write(tmp_path, lines, test_fmus["fmi2"])
    text = error_of(path)
    assert text.startswith(f"{path}:{where}: ") and message in text


def test_duplicate_fmu_names_are_refused(tmp_path: Path, test_fmus: dict[str, Path]) -> None:
    """Two FMUs with one name would write the same plant/<name> key."""
    path = write(tmp_path, "file: joint.fmu\noutputs: [angle]\n", test_fmus["fmi2"])
    path.write_text(path.read_text() + "  - {name: joint, file: joint.fmu, outputs: [velocity]}\n")
    assert error_of(path) == f"{path}:7: field `fmus[1].name`: duplicate FMU name 'joint' (first at fmus[0])"
