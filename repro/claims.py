"""A claim of the paper beside our number (one row of REPORT.md's table), and helpers the
experiments share to judge them."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from repro.data import EvalResult, Stat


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


def in_worlds(results: list[EvalResult], worlds: tuple[str, ...]) -> list[EvalResult]:
    """The evaluations that ran in one of ``worlds``."""
    return [(item, r) for item, r in results if item.world in worlds]


@dataclass(frozen=True)
class Worst:
    """Eq. (5) collisions of the worst checkpoint (highest mean over seeds)."""

    rate: Stat  # its collision rate, mean over seeds (one value: the worst mean)
    per_100m: Stat  # its collisions per 100 m travelled, over seeds
    rates: dict[int, list[float]]  # collision rates of every checkpoint, per seed

    def text(self) -> str:
        """The table cell: the worst rate, all checkpoints' mean and max, per 100 m."""
        if self.rate.count == 0:
            return "n/a"
        values = [v for vs in self.rates.values() for v in vs]
        return (f"{self.rate.pct()} (all: mean {np.mean(values):.1%}, max {max(values):.1%}); "
                f"{self.per_100m.num(2)} per 100 m")


def worst_checkpoint(results: list[EvalResult], rho: int | None) -> Worst:
    """The Eq. (5) evaluations of ``results`` at target ``rho``: the worst checkpoint."""
    rates = by_checkpoint(results, "vote", rho, "collision_rate")
    if not rates:
        return Worst(Stat.of([]), Stat.of([]), {})
    worst = max(rates, key=lambda c: float(np.mean(rates[c])))
    per_100m = by_checkpoint(results, "vote", rho, "collisions_per_100m")[worst]
    return Worst(Stat.of([float(np.mean(rates[worst]))]), Stat.of(per_100m), rates)


def correlation(pairs: list[tuple[float, float]]) -> float | None:
    if len(pairs) < 3:
        return None
    data = np.asarray(pairs)
    if data[:, 0].std() == 0 or data[:, 1].std() == 0:
        return None
    return float(np.corrcoef(data[:, 0], data[:, 1])[0, 1])


def correlation_within(rows: list[tuple[object, float, float]]) -> float | None:
    """The correlation of (x, y) after subtracting each group's means: what is left once the
    groups (e.g. checkpoint, world, target noise) explain what they can."""
    groups: dict[object, list[tuple[float, float]]] = {}
    for group, x, y in rows:
        groups.setdefault(group, []).append((x, y))
    pairs = []
    for members in groups.values():
        data = np.asarray(members)
        pairs += [tuple(row) for row in data - data.mean(axis=0)]
    return correlation(pairs)
