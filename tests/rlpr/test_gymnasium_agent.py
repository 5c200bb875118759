"""docs/gymnasium.md's tabular agent runs as written and reaches the success it states."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "gymnasium.md"
STATED = 35  # "at least 35 of 100" in docs/gymnasium.md


def agent_code() -> str:
    text = DOC.read_text()
    section = text[text.index("## A tabular agent"):]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match is not None, "docs/gymnasium.md: no python block under 'A tabular agent'"
    return match.group(1)


def test_the_doc_states_what_this_test_checks() -> None:
    assert f"at least {STATED} of 100" in DOC.read_text()
    code = agent_code()
    assert 35 <= len(code.strip().splitlines()) <= 60  # about forty lines of agent


@pytest.mark.slow(seconds=25)
def test_the_tabular_agent_reaches_the_stated_success() -> None:
    result = subprocess.run([sys.executable, "-c", agent_code()], cwd=ROOT, capture_output=True,
                            text=True, timeout=900, check=False)
    assert result.returncode == 0, result.stderr[-2000:]
    found = re.search(r"reach the goal after 1500 episodes: (\d+)/100", result.stdout)
    assert found is not None, result.stdout
    assert int(found.group(1)) >= STATED, result.stdout
