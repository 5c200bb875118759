"""The house stays walkable: no source module over 450 lines, no folder (tests included) of
more than 15 modules, and no module name that means two things in two packages.

A limit here is a prompt to split by concept, not a number to squeeze under: when a module
grows past it, find the second concept it holds and give that its own file.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("sim", "rlpr", "repro", "app", "bench")
MAX_LINES = 450
MAX_MODULES = 15

SAME_MEANING = {
    "env.py": "the Gymnasium env: raw (sim) and with the RLPR observation (rlpr)",
    "reference.py": "the plain, obviously-right twin of a package's kernels",
    "transfer.py": "the equations (rlpr) and the command that runs them (app.commands)",
    "world.py": "the world model (sim) and the command group for world files (app.commands)",
    "runs.py": "training-run folders (rlpr) and their REST resource (app.api)",
    "readings.py": "the readings (rlpr) and the command that lists them (app.commands)",
    "errors.py": "the CLI's user errors (app) and the REST API's error answers (app.api)",
    "simulator.py": "the simulator (sim) and the harness that measures it (bench)",
    "training.py": "the training protocol (rlpr) and the harness that measures it (bench)",
}
"""Module names that stand in two places with one meaning: a concept and its command or
resource. Any other repeated name is a module that should be renamed."""


def source_modules() -> list[Path]:
    return [path for package in PACKAGES for path in sorted((ROOT / package).rglob("*.py"))]


def test_no_module_is_over_the_limit() -> None:
    long = {str(path.relative_to(ROOT)): n for path in source_modules()
            if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def test_no_folder_holds_more_than_15_modules() -> None:
    folders: dict[Path, int] = defaultdict(int)
    for path in [*source_modules(), *sorted((ROOT / "tests").rglob("*.py"))]:
        if path.name != "__init__.py":
            folders[path.parent] += 1
    crowded = {str(folder.relative_to(ROOT)): n for folder, n in folders.items()
               if n > MAX_MODULES}
    assert not crowded, f"folders of more than {MAX_MODULES} modules: {crowded}"


def test_a_repeated_module_name_has_one_meaning() -> None:
    places: dict[str, list[str]] = defaultdict(list)
    for path in source_modules():
        if path.name not in ("__init__.py", "__main__.py"):
            places[path.name].append(str(path.relative_to(ROOT)))
    repeated = {name: where for name, where in places.items()
                if len(where) > 1 and name not in SAME_MEANING}
    assert not repeated, f"module names in several places: {repeated}"
