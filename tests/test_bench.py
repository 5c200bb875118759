"""``rlpr-lab bench --json --quick`` ends with one JSON object holding every figure."""

from __future__ import annotations

import json

import pytest

from app.cli import main
from app.commands.bench import BENCHMARKS

KEYS = {"sim_steps_per_s", "sim_noisy_steps_per_s", "reference_steps_per_s", "reference_ratio",
        "env_steps_per_s", "train_steps_per_s", "train_40k_seconds_extrapolated"}


def test_bench_quick_json(capsys: pytest.CaptureFixture[str]) -> None:
    # every entry but the web one, which drives a real browser (run it with --only web)
    assert main(["bench", "--json", "--quick",
                 *[f"--only={name}" for name in BENCHMARKS if name != "web"]]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    figures = json.loads(lines[-1])
    assert set(figures) >= KEYS
    single = {name for name in BENCHMARKS if name not in ("train", "web")}  # several figures
    assert single <= set(figures)
    for key in KEYS:
        assert isinstance(figures[key], float) and figures[key] > 0, key
    assert figures["machine"]["cpu_count"] >= 1
    assert {"python", "numba"} <= set(figures["machine"])
    assert any("sim_steps_per_s" in line for line in lines[:-1])  # the readable table


def test_bench_rejects_tiny_step_counts(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--steps", "10"]) == 2
    assert "rlpr-lab: error: --steps must be at least 1000, got 10" in capsys.readouterr().err
