"""A claim of the paper beside our number (one row of REPORT.md's table), and helpers the
experiments share to judge them."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from rlpr.experiments.data import EvalResult, Stat


@dataclass(frozen=True)
class Claim:
    """One row of the table: a claim of the paper, our measurement and the criterion."""

    experiment: str
    what: str
    paper: str
    ours: str
    criterion: str
    status: str  # "matches", "differs", "no data" or "info" (no criterion)


def status(ok: bool | None, *stats: Stat) -> str:
    """``matches`` / ``differs``, or ``no data`` when a number is missing."""
    if any(s.count == 0 for s in stats) or ok is None:
        return "no data"
    return "matches" if ok else "differs"


def monotone(values: list[float], tolerance: float = 0.02) -> bool:
    """Non-increasing, allowing each step to rise by ``tolerance``."""
    return all(b <= a + tolerance for a, b in itertools.pairwise(values))


def noise(rho: int | None) -> str:
    return "perfect lines" if rho is None else f"rho = {rho}"


def by_checkpoint(results: list[EvalResult], method: str, rho: int | None,
                  key: str) -> dict[int, list[float]]:
    """``key`` of the evaluations of ``method`` at target ``rho``, by checkpoint."""
    found: dict[int, list[float]] = {}
    for item, result in results:
        if item.method == method and item.rho == rho:
            found.setdefault(int(result["checkpoint"]), []).append(float(result[key]))
    return found


def worst_checkpoint(results: list[EvalResult],
                     rho: int | None) -> tuple[Stat, dict[int, list[float]]]:
    """Eq. (5) collision rates by checkpoint at target ``rho``, and the worst checkpoint's mean
    over seeds."""
    per = by_checkpoint(results, "vote", rho, "collision_rate")
    return Stat.of([max(float(np.mean(v)) for v in per.values())] if per else []), per


def pooled(per: dict[int, list[float]]) -> str:
    values = [v for vs in per.values() for v in vs]
    return f"mean {np.mean(values):.1%}, max {max(values):.1%}" if values else "n/a"


def correlation(pairs: list[tuple[float, float]]) -> float | None:
    if len(pairs) < 3:
        return None
    data = np.asarray(pairs)
    if data[:, 0].std() == 0 or data[:, 1].std() == 0:
        return None
    return float(np.corrcoef(data[:, 0], data[:, 1])[0, 1])
