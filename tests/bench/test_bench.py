"""``rlpr-lab bench --json --quick`` ends with one JSON object holding every figure."""

from __future__ import annotations

import json

import pytest

from app.cli import main
from bench.command import BENCHMARKS

KEYS = {"sim_steps_per_s", "sim_noisy_steps_per_s", "reference_steps_per_s", "reference_ratio",
        "env_steps_per_s", "train_steps_per_s", "train_40k_seconds_extrapolated"}
FRAME_KEYS = {"frame_us_robot", "frame_us_rays", "frame_us_pieces", "frame_us_regions",
              "frame_us_status", "frame_us_send", "frame_us_total", "frames_per_s"}
CHURN_KEYS = {"churn_steady_max_gap_ms", "churn_leave_max_gap_ms", "churn_leave_fps",
              "churn_join_max_gap_ms"}


@pytest.mark.slow(seconds=45)
def test_bench_quick_json(capsys: pytest.CaptureFixture[str]) -> None:
    # every entry but the web one, which drives a real browser (run it with --only web), the
    # soak, a minute even when quick (tests/bench/test_soak.py runs it), and the step profile,
    # two trainings even when quick (tests/bench/test_step_profile.py runs it small)
    assert main(["bench", "--json", "--quick", *[f"--only={name}" for name in BENCHMARKS
                                                 if name not in ("web", "soak", "profile")]]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    figures = json.loads(lines[-1])
    assert set(figures) >= KEYS | FRAME_KEYS | CHURN_KEYS
    for key in FRAME_KEYS | CHURN_KEYS:  # issue 13: where a frame's server time goes; churn
        assert figures[key] > 0, key
    single = {name for name in BENCHMARKS
              if name not in ("train", "web", "frames", "soak", "churn", "profile")}
    assert single <= set(figures)
    for key in KEYS:
        assert isinstance(figures[key], float) and figures[key] > 0, key
    assert figures["machine"]["cpu_count"] >= 1
    assert {"python", "numba"} <= set(figures["machine"])
    # the machine's state while measuring: its pace before and after, the CPU the host took
    machine = figures["machine"]
    assert machine["pace_before_steps_per_s"] > 0 and machine["pace_after_steps_per_s"] > 0
    assert machine["steal_share"] is None or 0.0 <= machine["steal_share"] <= 1.0
    assert any(line.strip().startswith("machine pace") for line in lines[:-1])
    assert any("sim_steps_per_s" in line for line in lines[:-1])  # the readable table


def test_bench_rejects_tiny_step_counts(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--steps", "10"]) == 2
    assert "rlpr-lab: error: --steps must be at least 1000, got 10" in capsys.readouterr().err


def test_web_parts_without_the_test_extras_say_what_to_install(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    # a plain `pip install -e .` has neither httpx nor playwright (issue 12)
    import importlib.util

    real = importlib.util.find_spec
    def find_spec(name: str, *args: object) -> object:
        return None if name in ("httpx", "playwright") else real(name, *args)  # type: ignore

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    assert main(["bench", "--quick", "--only", "web", "--only", "soak"]) == 0
    err = capsys.readouterr().err
    assert ("rlpr-lab bench: web skipped: needs httpx and playwright: "
            "pip install -e '.[test]'") in err
    assert "rlpr-lab bench: soak skipped: needs httpx: pip install -e '.[test]'" in err
    assert "Traceback" not in err


def test_the_host_share_is_the_stolen_part_of_the_ticks_between_the_readings() -> None:
    from bench.simulator import MachineWatch

    watch = MachineWatch(pace_before=1.0, ticks_before=(1_000, 40), ticks_after=(1_400, 140))
    assert watch.steal_share == 0.25  # 100 of the 400 ticks in between
    assert MachineWatch(pace_before=1.0).steal_share is None  # no /proc/stat


def test_a_viewer_whose_connection_fails_says_why_instead_of_counting_nothing_silently() -> None:
    import asyncio

    from bench.clients import Viewer, free_port

    viewer = Viewer()
    asyncio.run(viewer.run(f"http://127.0.0.1:{free_port()}/", asyncio.Event()))
    assert viewer.frames == 0 and viewer.error is not None
    assert viewer.error.startswith(("ConnectionRefusedError", "OSError")), viewer.error
