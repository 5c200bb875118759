"""``app.warmup``: the kernels compiled before a server serves, and a word when that is slow."""

from __future__ import annotations

import re
import time

import pytest

from app import warmup


def test_cached_kernels_load_without_a_word() -> None:
    warmup.compile_kernels(lambda line: None)  # compiled now, if they were not yet
    said: list[str] = []
    seconds = warmup.compile_kernels(said.append)
    assert said == [] and seconds < warmup.NOTICE_AFTER


def test_a_slow_compile_is_announced_before_and_timed_after(
        monkeypatch: pytest.MonkeyPatch) -> None:
    said: list[tuple[float, str]] = []
    start = time.perf_counter()
    monkeypatch.setattr(warmup, "warm_live", lambda: time.sleep(3.6))
    warmup.compile_kernels(lambda line: said.append((time.perf_counter() - start, line)))
    assert [line.split(" ")[0] for _, line in said] == ["compiling", "kernels"], said
    assert said[0][0] < 3.5  # said while compiling, not after
    assert re.fullmatch(r"kernels compiled in \d+ s", said[1][1]), said


def test_a_failing_warm_up_is_raised_in_the_caller(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken() -> None:
        raise RuntimeError("no world")

    monkeypatch.setattr(warmup, "warm_live", broken)
    with pytest.raises(RuntimeError, match="no world"):
        warmup.compile_kernels(lambda line: None)


def test_the_evaluation_warm_up_compiles_what_evaluating_a_real_policy_runs() -> None:
    """Each policy kind the demos ship (tabular and GRLPR, both variants, a psi_r-only
    transfer) runs the kernel the warm-up compiled: no second compile on its first run."""
    from pathlib import Path

    from rlpr.evaluation import EvalConfig, evaluate, evaluation_episodes, load_any_policy
    from sim.config import SimConfig
    from sim.loading import load_world

    warmup.compile_kernels(lambda line: None, ("evaluation",))
    compiled = list(evaluation_episodes.signatures)
    demos = sorted((Path(__file__).resolve().parents[2] / "demos").glob("*.npz"))
    assert len(demos) >= 2
    for path in demos:
        policy = load_any_policy(path)
        evaluate(policy, load_world("office"), SimConfig(rho=5.0), EvalConfig(runs=1, steps=5))
    assert list(evaluation_episodes.signatures) == compiled, [p.name for p in demos]


def test_serving_starts_at_once_and_a_tab_waits_for_the_kernels(
        monkeypatch: pytest.MonkeyPatch, tmp_path: object) -> None:
    """rlpr-lab serve compiles in the background (the page answers meanwhile, /api/health
    says 'compiling'); a tab's setup waits for the first part; the worker processes wait for
    the file the environment names, which is written once that part is there."""
    from pathlib import Path

    marker = Path(str(tmp_path)) / "ready"
    monkeypatch.setenv(warmup.READY_MARKER, str(marker))
    monkeypatch.setattr(warmup, "_current", None)
    monkeypatch.setattr(warmup, "warm_live", lambda: time.sleep(0.6))
    monkeypatch.setattr(warmup, "warm_training", lambda: time.sleep(0.3))
    start = time.perf_counter()
    work = warmup.start_compiling()
    assert warmup.compiling() and not marker.exists()
    warmup.wait_until_ready()
    assert 0.5 < time.perf_counter() - start < 0.85  # the tab's part only, not training
    assert not warmup.compiling() and marker.read_text() == "ready"
    assert work.wait(5) and work.seconds is not None and work.seconds >= 0.85
    # a worker process: no compile of its own, the serving process's file
    monkeypatch.setattr(warmup, "_current", None)
    marker.unlink()
    assert warmup.compiling()
    marker.write_text("ready")
    warmup.wait_until_ready(timeout=1)
    assert not warmup.compiling()
    monkeypatch.delenv(warmup.READY_MARKER)
    assert not warmup.compiling()  # not served by `rlpr-lab serve`: nothing to wait for
