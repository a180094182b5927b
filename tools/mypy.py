"""Run mypy on the ardoise package from a fresh clone (the CI's type check).

pyproject.toml maps folders into the one ``ardoise`` package ([tool.setuptools.package-dir]:
core/ -> ardoise, bus/ -> ardoise.bus, ...), and mypy resolves modules by folder name only:
it finds neither that mapping nor the editable install's import hook. So this script lays
the package out as Python sees it, a tree of links to the source files under build/mypy/
(git-ignored; mypy_path in [tool.mypy] points there), then runs mypy with the [tool.mypy]
configuration (which modules, how strict) and writes the paths it reports back as the
source files' own (build/mypy/ardoise/bus/keys.py -> bus/keys.py).

    python tools/mypy.py              # the modules [tool.mypy] lists
    python tools/mypy.py -m ardoise.sim.world   # any other mypy arguments instead
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TREE = ROOT / "build" / "mypy"  # the [tool.mypy] mypy_path


def lay_out(root: Path, tree: Path) -> dict[str, str]:
    """Link every module of every mapped package into tree; return {tree path: source path}, both relative to root."""
    config = tomllib.loads((root / "pyproject.toml").read_text())
    package_dir: dict[str, str] = config["tool"]["setuptools"]["package-dir"]
    shutil.rmtree(tree, ignore_errors=True)
    links: dict[str, str] = {}
    for package, folder in package_dir.items():
        target = tree.joinpath(*package.split("."))
        target.mkdir(parents=True, exist_ok=True)
        for source in sorted((root / folder).iterdir()):
            if source.suffix in (".py", ".pyi") and source.is_file():
                link = target / source.name
                link.symlink_to(os.path.relpath(source, target))
                links[str(link.relative_to(root))] = str(source.relative_to(root))
    return links


def main(argv: list[str]) -> int:
    links = lay_out(ROOT, TREE)
    run = subprocess.run([sys.executable, "-m", "mypy", *argv], cwd=ROOT, capture_output=True, text=True)
    for stream, text in ((sys.stdout, run.stdout), (sys.stderr, run.stderr)):
        for line in text.splitlines(keepends=True):
            path, sep, rest = line.partition(":")
            stream.write(links.get(path, path) + sep + rest)
    return run.returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
