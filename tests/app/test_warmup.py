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
