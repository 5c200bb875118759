"""Reading what the jobs of an experiment wrote, and :class:`Stat`, a number over seeds."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from repro.jobs import read_conf
from repro.plans import EvalItem, Plan, Scale, eval_config, series_key
from repro.sweep import job_dir, job_key, read_done
from rlpr.runs import read_curves

SMOOTH_BLOCKS = 10  # moving mean of the learning curves, per seed, in the figures
EvalResult = tuple[EvalItem, dict[str, Any]]


@dataclass(frozen=True)
class RunData:
    seed: int
    key: str
    summary: dict[str, Any]
    episodes: np.ndarray  # (blocks,)
    success: np.ndarray
    collision: np.ndarray
    conf: list[dict[str, Any]]


@dataclass(frozen=True)
class Stat:
    """Mean and min-max of one number over seeds."""

    mean: float
    low: float
    high: float
    count: int

    @staticmethod
    def of(values: list[float]) -> Stat:
        if not values:
            return Stat(float("nan"), float("nan"), float("nan"), 0)
        data = np.asarray(values, dtype=np.float64)
        return Stat(float(data.mean()), float(data.min()), float(data.max()), len(values))

    def pct(self) -> str:
        if self.count == 0:
            return "n/a"
        spread = f" ({self.low:.0%}-{self.high:.0%})" if self.count > 1 else ""
        return f"{self.mean:.1%}{spread}"

    def num(self, digits: int = 3) -> str:
        if self.count == 0:
            return "n/a"
        spread = f" ({self.low:.{digits}f}-{self.high:.{digits}f})" if self.count > 1 else ""
        return f"{self.mean:.{digits}f}{spread}"


def is_complete(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> bool:
    """Every job of ``plan`` for ``seeds`` has its ``done.json``."""
    for seed in seeds:
        for series in plan.series:
            if read_done(out, "train", series_key(plan, series, seed)) is None:
                return False
        for item in plan.evals:
            config = eval_config(plan, item, scale, seed).model_dump()
            if read_done(out, "eval", job_key("eval", config, seed)) is None:
                return False
    return True


def series_runs(plan: Plan, label: str, seeds: list[int], out: Path) -> list[RunData]:
    """The finished runs of the series ``label``, one per seed."""
    series = plan.get(label)
    found = []
    for seed in seeds:
        key = series_key(plan, series, seed)
        done = read_done(out, "train", key)
        if done is None:
            continue
        folder = job_dir(out, "train", key)
        try:
            blocks = read_curves(folder / "curves.csv")
            if not blocks:
                raise ValueError("holds no test block")
        except (OSError, ValueError) as error:
            why = error.strerror if isinstance(error, OSError) else str(error)
            raise ValueError(f"{folder / 'curves.csv'}: {why} (remove {folder} to run it "
                             "again)") from None
        found.append(RunData(
            seed, key, done, np.array([b.episode for b in blocks]),
            np.array([b.success_rate for b in blocks]),
            np.array([b.collision_rate for b in blocks]), read_conf(folder / "conf.csv")))
    return found


def eval_results(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[EvalResult]:
    """(EvalItem, result) for every evaluation of ``plan`` that finished."""
    found = []
    for item in plan.evals:
        for seed in seeds:
            config = eval_config(plan, item, scale, seed).model_dump()
            done = read_done(out, "eval", job_key("eval", config, seed))
            if done is not None:
                found.append((item, done))
    return found


def final(runs: list[RunData], key: str) -> Stat:
    return Stat.of([float(r.summary[key]) for r in runs])


def mean_over_training(runs: list[RunData]) -> Stat:
    """Mean test success over all test blocks: the area under the learning curve."""
    return Stat.of([float(r.success.mean()) for r in runs if r.success.size])


def curve_end(runs: list[RunData], key: str, share: float) -> tuple[Stat, Stat]:
    """``key`` ("success" or "collision") of the test blocks over the last ``share`` of
    training and over the ``share`` before it, means per seed: (before, last)."""
    before, last = [], []
    for run in runs:
        values = run.success if key == "success" else run.collision
        width = max(1, round(values.size * share))
        if values.size >= 2 * width:
            before.append(float(values[-2 * width:-width].mean()))
            last.append(float(values[-width:].mean()))
    return Stat.of(before), Stat.of(last)


def last_conf(runs: list[RunData], index: int = -1) -> Stat:
    return Stat.of([float(r.conf[index]["conf_vote"]) for r in runs if r.conf])


def smooth(values: np.ndarray, window: int = SMOOTH_BLOCKS) -> np.ndarray:
    """Moving mean over the last ``window`` blocks (shorter at the start)."""
    sums = np.cumsum(np.concatenate([[0.0], values]))
    idx = np.arange(1, values.size + 1)
    start = np.maximum(0, idx - window)
    return (sums[idx] - sums[start]) / (idx - start)
