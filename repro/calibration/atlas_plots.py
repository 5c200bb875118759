"""The atlas's pictures (see ``atlas.py``): sensitivity, one-at-a-time, random design, halving."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from repro.calibration.atlas import Row
from repro.calibration.design import BASE, CONTINUOUS, OAT_LEVELS
from repro.experiments.figures import pyplot, save_both


@dataclass(frozen=True)
class ClaimSpec:
    key: str  # a figure of Row.figures
    label: str
    target: float
    better: str  # "higher", "lower" or "closer" (to target)
    calibration: bool  # used to choose (else validation: reported only)


CLAIMS = (
    ClaimSpec("fig5_success_perfect", "Fig. 5 success, perfect lines", 0.95, "higher", True),
    ClaimSpec("fig5_success_rho10", "Fig. 5 success, rho = 10", 0.95, "higher", True),
    ClaimSpec("fig5_success_rho20", "Fig. 5 success, rho = 20", 0.95, "higher", True),
    ClaimSpec("eq5_office_perfect_collision_rate", "Eq. (5) collisions in office", 0.02,
              "lower", True),
    ClaimSpec("conf_perfect", "Conf(pi'), perfect lines", 0.434, "closer", False),
    ClaimSpec("conf_rho10", "Conf(pi'), rho = 10", 0.232, "closer", False),
    ClaimSpec("eq5_office_like_perfect_collision_rate",
              "Eq. (5) collisions, office-like targets", 0.02, "lower", False),
    ClaimSpec("eq5_office_like_rho10_collision_rate",
              "Eq. (5) collisions, office-like, target rho = 10", 0.10, "lower", False),
    ClaimSpec("eq5_floor_perfect_collision_rate", "Eq. (5) collisions in floor (stress)", 0.02,
              "lower", False),
)


def _gain(spec: ClaimSpec, base: float, value: float) -> float:
    """How much better ``value`` is than ``base`` for this claim (negative: worse)."""
    if spec.better == "higher":
        return value - base
    if spec.better == "lower":
        return base - value
    return abs(base - spec.target) - abs(value - spec.target)


def screen_rows(rows: list[Row]) -> list[Row]:
    first = rows[0].rung.name if rows else ""
    return [r for r in rows if r.rung.name == first]


def sensitivity(rows: list[Row], folder: Path) -> list[Path]:
    """Rows: choices; columns: claims; cell: the level that moves the claim most from the base,
    coloured by how much better (green) or worse (red) it makes it."""
    screen = {r.candidate.name: r for r in screen_rows(rows)}
    if "base" not in screen:
        return []
    base = screen["base"].figures
    dims = list(OAT_LEVELS)
    gain = np.full((len(dims), len(CLAIMS)), np.nan)
    label = [["" for _ in CLAIMS] for _ in dims]
    for i, dim in enumerate(dims):
        for j, spec in enumerate(CLAIMS):
            best = None
            for r in screen.values():
                if r.candidate.dimension != dim or math.isnan(r.figures[spec.key]):
                    continue
                g = _gain(spec, base[spec.key], r.figures[spec.key])
                if best is None or abs(g) > abs(best[0]):
                    best = (g, getattr(r.candidate.reading, dim), r.figures[spec.key])
            if best is not None:
                gain[i, j] = best[0]
                label[i][j] = f"{_short(best[1])}\n{best[2]:.2f}"
    plt = pyplot()
    figure, ax = plt.subplots(figsize=(13, 10))
    limit = np.nanmax(np.abs(gain)) if np.isfinite(gain).any() else 1.0
    ax.imshow(gain, cmap="RdYlGn", vmin=-limit, vmax=limit, aspect="auto")
    for i in range(len(dims)):
        for j in range(len(CLAIMS)):
            ax.text(j, i, label[i][j], ha="center", va="center", fontsize=6.5)
    ax.set_xticks(range(len(CLAIMS)), [("* " if s.calibration else "") + s.label
                                       for s in CLAIMS], rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(dims)), [f"{d} (base {_short(getattr(BASE, d))})" for d in dims],
                  fontsize=8)
    ax.set_title("Which claim hangs on which choice: the one-at-a-time level that moves each "
                 "claim most from the base\n(cell: that level and the claim's value; green "
                 "better, red worse; * calibration claims; screen: 10,000 episodes, seed 0)",
                 fontsize=10)
    figure.tight_layout()
    return save_both(figure, folder / "sensitivity")


def _short(value: Any) -> str:
    if value is None:
        return "perfect"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value).lower()


def oat(rows: list[Row], folder: Path) -> list[Path]:
    """One picture per claim: small multiples, one panel per choice, its levels on x."""
    screen = {r.candidate.name: r for r in screen_rows(rows)}
    if "base" not in screen:
        return []
    paths = []
    plt = pyplot()
    for spec in CLAIMS:
        figure, axes = plt.subplots(4, 5, figsize=(15, 10), sharey=True)
        for ax, dim in zip(axes.flat, OAT_LEVELS, strict=False):
            levels = [getattr(BASE, dim), *OAT_LEVELS[dim]]
            names = ["base", *[r.candidate.name for r in screen.values()
                               if r.candidate.dimension == dim]]
            found = [(_short(getattr(screen[n].candidate.reading, dim)),
                      screen[n].figures[spec.key]) for n in names if n in screen]
            found.sort(key=lambda item: _order(item[0], levels))
            xs = range(len(found))
            ax.plot(xs, [v for _, v in found], "o-", color="C0")
            ax.plot([i for i, (k, _) in enumerate(found) if k == _short(getattr(BASE, dim))],
                    [v for k, v in found if k == _short(getattr(BASE, dim))], "s",
                    color="C3", ms=8, label="base")
            ax.axhline(spec.target, color="0.5", ls=":", lw=1)
            ax.set_xticks(list(xs), [k for k, _ in found], fontsize=7)
            ax.set_title(dim, fontsize=9)
            ax.grid(alpha=0.3)
        for ax in list(axes.flat)[len(OAT_LEVELS):]:
            ax.axis("off")
        figure.suptitle(f"{spec.label}: every one-at-a-time level (screen, 10,000 episodes, "
                        f"seed 0); dotted: the paper's {spec.target:g}; red square: the base",
                        fontsize=11)
        figure.tight_layout()
        paths += save_both(figure, folder / f"oat-{spec.key}")
    return paths


def _order(level: str, levels: list[Any]) -> int:
    names = [_short(v) for v in levels]
    ordered = sorted(names, key=lambda n: (_as_number(n), n))
    return ordered.index(level) if level in ordered else len(ordered)


def _as_number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.inf


def random_design(rows: list[Row], folder: Path) -> list[Path]:
    """Each claim against each continuous choice over the random design (screen)."""
    found = [r for r in screen_rows(rows) if r.candidate.part == "random"]
    if not found:
        return []
    paths = []
    plt = pyplot()
    for spec in CLAIMS[:4] + CLAIMS[6:8]:
        figure, axes = plt.subplots(3, 4, figsize=(14, 9), sharey=True)
        for ax, dim in zip(axes.flat, CONTINUOUS, strict=True):
            xs = [float(getattr(r.candidate.reading, dim)) for r in found]
            ys = [r.figures[spec.key] for r in found]
            ax.scatter(xs, ys, s=14, color="C0")
            ax.axhline(spec.target, color="0.5", ls=":", lw=1)
            ax.set_title(dim, fontsize=9)
            ax.grid(alpha=0.3)
        figure.suptitle(f"{spec.label} over the {len(found)} readings of the random design "
                        "(screen, 10,000 episodes, seed 0)", fontsize=11)
        figure.tight_layout()
        paths += save_both(figure, folder / f"random-{spec.key}")
    return paths


def halving(rows: list[Row], folder: Path) -> list[Path]:
    """Loss of every reading on every rung it reached."""
    if not rows:
        return []
    rungs = list(dict.fromkeys(r.rung.name for r in rows))
    by_reading: dict[str, dict[int, float]] = {}
    for r in rows:
        by_reading.setdefault(r.candidate.name, {})[rungs.index(r.rung.name)] = r.claims.loss
    plt = pyplot()
    figure, ax = plt.subplots(figsize=(9, 6))
    for name, points in by_reading.items():
        xs = sorted(points)
        if len(xs) > 1:
            ax.plot(xs, [points[x] for x in xs], "o-", lw=1, ms=3)
            ax.annotate(name, (xs[-1], points[xs[-1]]), fontsize=6, xytext=(4, 0),
                        textcoords="offset points")
        else:
            ax.plot(xs, [points[x] for x in xs], ".", color="0.6", ms=4)
    ax.set_xticks(range(len(rungs)), rungs)
    ax.set_ylabel("loss (sum of the shortfalls from the paper's figures)")
    ax.set_title("Successive halving: every reading's loss on every rung it reached")
    ax.grid(alpha=0.3)
    figure.tight_layout()
    return save_both(figure, folder / "halving")


def write_plots(rows: list[Row], folder: Path) -> list[Path]:
    return (sensitivity(rows, folder) + oat(rows, folder) + random_design(rows, folder)
            + halving(rows, folder))
