"""YAML spec files: typed conversion, and errors that name the file, the field path and the line."""

from __future__ import annotations

import textwrap
from pathlib import Path

import msgspec
import pytest

from ardoise.errors import SpecError
from ardoise.spec import loader as specfile


class Item(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str
    n: int = 1


class Doc(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    title: str
    items: list[Item] = []
    options: dict[str, int] = {}


TEXT = """\
title: demo
items:
  - name: first
    n: 2
  - {name: second}
"""


def write(tmp_path: Path, text: str, name: str = "doc.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def error_of(tmp_path: Path, text: str) -> tuple[str, Path]:
    path = write(tmp_path, text)
    with pytest.raises(SpecError) as info:
        specfile.load(path, Doc)
    return str(info.value), path


def test_load_converts_into_the_typed_spec(tmp_path: Path) -> None:
    """A valid file becomes the frozen struct, with its text and line map."""
    path = write(tmp_path, TEXT)
    doc, lines, text = specfile.load(path, Doc)
    assert doc == Doc(title="demo", items=[Item(name="first", n=2), Item(name="second")])
    assert text == TEXT
    assert lines[("items", 0, "n")] == 4 and lines[("items", 1)] == 5


def test_parse_yaml_maps_every_field_path_to_its_line() -> None:
    """parse_yaml gives the plain data and a line for the root, every field and every item."""
    data, lines = specfile.parse_yaml(TEXT, "doc.yaml")
    assert data["items"][1] == {"name": "second"}
    assert lines == {
        (): 1,
        ("title",): 1,
        ("items",): 3,  # a block value's line: where the offending value starts
        ("items", 0): 3,
        ("items", 0, "name"): 3,
        ("items", 0, "n"): 4,
        ("items", 1): 5,
        ("items", 1, "name"): 5,
    }


def test_line_of_falls_back_to_the_nearest_parent() -> None:
    """line_of a path without a line of its own is its nearest parent's."""
    _, lines = specfile.parse_yaml(TEXT, "doc.yaml")
    assert specfile.line_of(lines, ("items", 1, "n")) == 5
    assert specfile.line_of(lines, ("nothing", 3)) == 1


def test_wrong_type_names_file_field_and_line(tmp_path: Path) -> None:
    """A value of the wrong type is reported at its line, with its field path and both types."""
    message, path = error_of(tmp_path, TEXT.replace("n: 2", "n: two"))
    assert message == f"{path}:4: field `items[0].n`: Expected `int`, got `str`"


def test_conversion_is_strict(tmp_path: Path) -> None:
    """A quoted number is not accepted where an int is expected."""
    message, path = error_of(tmp_path, TEXT.replace("n: 2", 'n: "2"'))
    assert message == f"{path}:4: field `items[0].n`: Expected `int`, got `str`"


def test_missing_required_field_is_named(tmp_path: Path) -> None:
    """A missing required field is reported on its parent's line, with its name."""
    message, path = error_of(tmp_path, TEXT.replace("{name: second}", "{n: 3}"))
    assert message == f"{path}:5: field `items[1]`: missing required field `name`"


def test_unknown_field_is_named(tmp_path: Path) -> None:
    """A field the spec does not have is reported with its name, its path and its line."""
    message, path = error_of(tmp_path, TEXT.replace("{name: second}", "{name: second, colour: red}"))
    assert message == f"{path}:5: field `items[1].colour`: unknown field `colour`"


def test_unknown_field_points_at_its_own_line(tmp_path: Path) -> None:
    """An unknown top-level field on line 6 is reported at line 6."""
    message, path = error_of(tmp_path, TEXT + "colour: red\n")
    assert message.startswith(f"{path}:6: ")


def test_wrong_type_inside_a_mapping_value_names_its_line(tmp_path: Path) -> None:
    """A wrong value inside a dict field (like an agent's params) is reported at that field's line, not at the root."""
    message, path = error_of(tmp_path, TEXT + "options:\n  depth: deep\n")
    assert message.startswith(f"{path}:7: field `options")


def test_invalid_yaml_names_the_line(tmp_path: Path) -> None:
    """YAML that does not parse is reported with the line of the problem."""
    message, path = error_of(tmp_path, "items: []\ntitle: demo\n  bad: x\n")
    assert message == f"{path}:3: not valid YAML: mapping values are not allowed here"


def test_empty_file_is_refused(tmp_path: Path) -> None:
    """An empty file is refused, naming the mapping expected."""
    message, path = error_of(tmp_path, "")
    assert message == f"{path}: empty file, expected a mapping for Doc"


def test_not_a_mapping_is_refused(tmp_path: Path) -> None:
    """A file holding a list where a mapping is expected is refused at the root."""
    message, path = error_of(tmp_path, "- 1\n- 2\n")
    assert message == f"{path}:1: field `<root>`: Expected `object`, got `array`"


def test_missing_file_is_named(tmp_path: Path) -> None:
    """A file that does not exist is refused, naming the kind of file expected."""
    path = tmp_path / "none.yaml"
    with pytest.raises(SpecError) as info:
        specfile.load(path, Doc)
    assert str(info.value) == f"{path}: no such file (expected a YAML Doc file)"


def test_spec_error_for_semantic_checks() -> None:
    """spec_error formats a semantic failure like a conversion failure: file, line, field path."""
    _, lines = specfile.parse_yaml(TEXT, "doc.yaml")
    err = specfile.spec_error("doc.yaml", lines, ("items", 0, "n"), "must be even")
    assert str(err) == "doc.yaml:4: field `items[0].n`: must be even"
