"""Fixtures shared by unit and integration tests."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def test_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The project's test FMU (a damped joint) built from ``tests/fmu/*.c`` with the FMI headers
    fmpy ships, in every variant of ``tests/fmu/build.py``: fmi2, fmi3, model_exchange, win64_only.

    Fails, saying what to install, where there is no C compiler: never skips silently."""
    from tests.fmu.build import BuildError, build_all

    try:
        return build_all(tmp_path_factory.mktemp("fmus"))
    except BuildError as exc:
        pytest.fail(f"cannot build the test FMU: {exc}", pytrace=False)
