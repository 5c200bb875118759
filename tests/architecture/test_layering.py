"""The layers import downwards only (docs/architecture.md).

Every ``import`` and ``from ... import`` of every module is read from its syntax tree (lazy
imports inside functions and ``TYPE_CHECKING`` blocks included), so a contract cannot be
broken by an import that only runs sometimes.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("sim", "rlpr", "repro", "app", "bench")
MAY_IMPORT = {
    "sim": set(),
    "rlpr": {"sim"},
    "repro": {"sim", "rlpr"},
    "app": {"sim", "rlpr", "repro"},
    "bench": {"sim", "rlpr", "repro", "app"},
}
"""Which of our packages each may import (besides itself); nothing may import ``bench``."""

WEB_ROOMS = {"session": 0, "scene": 1, "panel": 2, "editor": 3, "teaching": 3, "server": 4}
"""The rooms of ``app.web`` from the bottom up: a room imports only rooms below it (and
itself); rooms of one level do not import each other."""

TEST_EXTRAS = {"httpx", "playwright", "pytest", "hypothesis", "schemathesis"}


def modules(package: str) -> Iterator[tuple[str, Path]]:
    for path in sorted((ROOT / package).rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        yield ".".join(parts), path


def imported(name: str, path: Path) -> Iterator[tuple[int, str]]:
    """(line, module) for every module ``path`` imports; ``from a import b`` gives ``a.b``
    too, so that importing a submodule by name counts as importing it."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    is_package = path.name == "__init__.py"
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against this module's package
                base = name.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            yield node.lineno, module
            for alias in node.names:
                yield node.lineno, f"{module}.{alias.name}"


def all_imports() -> Iterator[tuple[str, str, Path, int, str]]:
    for package in PACKAGES:
        for name, path in modules(package):
            for line, target in imported(name, path):
                yield package, name, path, line, target


def where(path: Path, line: int) -> str:
    return f"{path.relative_to(ROOT)}:{line}"


def test_layers_import_downwards_only() -> None:
    wrong = []
    for package, _name, path, line, target in all_imports():
        top = target.split(".")[0]
        if top in PACKAGES and top != package and top not in MAY_IMPORT[package]:
            wrong.append(f"{where(path, line)}: {package} imports {target}")
    assert not wrong, "imports against the layers:\n" + "\n".join(sorted(set(wrong)))


def test_only_bench_uses_the_test_extras() -> None:
    wrong = [f"{where(path, line)}: {target}" for package, _name, path, line, target
             in all_imports()
             if package != "bench" and target.split(".")[0] in TEST_EXTRAS]
    assert not wrong, "the served packages import a test extra:\n" + "\n".join(sorted(set(wrong)))


def _room(module: str) -> str | None:
    parts = module.split(".")
    if parts[:2] == ["app", "web"] and len(parts) > 2 and parts[2] in WEB_ROOMS:
        return parts[2]
    return None


def test_web_rooms_import_downwards_only() -> None:
    wrong = []
    for _package, name, path, line, target in all_imports():
        room, other = _room(name), _room(target)
        if room is None or other is None or room == other:
            continue
        if WEB_ROOMS[other] >= WEB_ROOMS[room]:
            wrong.append(f"{where(path, line)}: app.web.{room} imports {target}")
    assert not wrong, "imports against the web app's rooms:\n" + "\n".join(sorted(set(wrong)))


@pytest.mark.parametrize(("source", "module", "expected"), [
    ("import bench.web\n", "app.x", ["bench.web"]),
    ("from bench import web\n", "app.x", ["bench", "bench.web"]),
    ("def f():\n    from sim.world import World\n", "app.x", ["sim.world", "sim.world.World"]),
    ("from . import nodes\n", "app.web.scene.overlays", ["app.web.scene", "app.web.scene.nodes"]),
    ("from ..session import qmap\n", "app.web.scene.overlays",
     ["app.web.session", "app.web.session.qmap"]),
])
def test_imports_are_read_the_way_python_resolves_them(tmp_path: Path, source: str, module: str,
                                                       expected: list[str]) -> None:
    path = tmp_path / "m.py"
    path.write_text(source)
    assert [target for _line, target in imported(module, path)] == expected
