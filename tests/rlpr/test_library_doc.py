"""docs/library.md runs as written: its Python is extracted and run in a fresh interpreter,
through the public names of ``rlpr`` and ``sim`` only, and what it prints is what the text
says it prints."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

import rlpr
import sim

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "library.md"
FACES = {"rlpr": rlpr, "sim": sim}
NUMBER = r"(\d+(?:\.\d+)?)"


def python_blocks() -> list[str]:
    blocks = re.findall(r"^```python\n(.*?)^```", DOC.read_text(encoding="utf-8"), re.S | re.M)
    assert blocks, f"{DOC} has no ```python block"
    return blocks


def test_the_example_imports_public_names_only() -> None:
    for block in python_blocks():
        for node in ast.walk(ast.parse(block)):
            if isinstance(node, ast.Import):
                pytest.fail(f"import {node.names[0].name}: the example imports names, "
                            "from rlpr or sim")
            if isinstance(node, ast.ImportFrom):
                assert node.module in FACES, f"from {node.module} import ...: not a public face"
                private = {a.name for a in node.names} - set(FACES[node.module].__all__)
                assert not private, f"from {node.module} import {sorted(private)}: not in __all__"


@pytest.mark.slow
def test_the_example_runs_and_prints_what_the_doc_says() -> None:
    done = subprocess.run([sys.executable, "-c", "\n".join(python_blocks())], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    lines = done.stdout.splitlines()
    assert len(lines) == 4, done.stdout  # "It prints four lines"

    trained = re.fullmatch(rf"office: success rate {NUMBER} after (\d+) episodes", lines[0])
    assert trained, lines[0]
    assert 0.0 < float(trained[1]) <= 1.0, "the example's robot learned nothing"
    assert int(trained[2]) == 2000

    conf = re.fullmatch(rf"Conf\(pi'\) = {NUMBER}", lines[1])
    assert conf, lines[1]
    # Eq. (4) of Eq. (5)'s votes: above 0 once any code has data for every action, and at
    # most 2 (A - 1) / A = 4/3 for three actions (one +1 vote, two -1)
    assert 0.0 < float(conf[1]) <= 4 / 3

    for line, name in zip(lines[2:], ("GRLPR as learned", "Eq. (5) transfer"), strict=True):
        rates = re.fullmatch(rf"loop, {re.escape(name)}: success rate {NUMBER}, "
                             rf"collision rate {NUMBER}", line)
        assert rates, line
        success, collisions = float(rates[1]), float(rates[2])
        assert 0.0 <= success <= 1.0 and 0.0 <= collisions <= 1.0
        assert success + collisions <= 1.0 + 1e-9  # the rest timed out
        assert any(abs(k / 32 - success) <= 0.005 for k in range(33)), "not a share of 32 runs"
