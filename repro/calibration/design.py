"""The readings the calibration screens (``docs/results/calibration/PROTOCOL.md``, section 2).

Three parts, all fixed before any result is seen:

- **one-at-a-time**: :data:`BASE` and, for every dimension of :data:`OAT_LEVELS`, the base with
  that one field moved to each listed level;
- **random**: :data:`RANDOM_SIZE` readings from a seeded Latin hypercube over the whole space
  (continuous fields stratified, categorical ones uniform, holes always apart);
- **combined** (after rung 1, by the rule of :func:`combined_readings`): the base with the best
  level of the k most improving dimensions, for k in :data:`COMBINED_SIZES`.

Every reading gets a stable name (``base``, ``oat-turn_angle_deg-20``, ``random-07``,
``combined-3``); a reading's identity for the job keys is its full value set, not its name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rlpr.readings import FIRST_GUESS, Reading


def with_values(reading: Reading, **values: Any) -> Reading:
    """``reading`` with some fields changed, validated (every value inside its range)."""
    return Reading.model_validate({**reading.model_dump(), **values})


BASE = with_values(FIRST_GUESS, hole_placement="separate")
"""The first guess with its holes apart: the nearest reading that gives the paper's stated mean
of (rho + 1) / 2 + 1 pieces per 5 m wall (independent holes give 5.1 at rho = 10 and 6.9 at
rho = 20 where the paper states 6.5 and 11.5; tests/sim/test_noise.py)."""

OAT_LEVELS: dict[str, tuple[Any, ...]] = {
    "forward_step": (0.10, 0.20, 0.25),
    "turn_angle_deg": (5.0, 15.0, 20.0, 25.0),
    "turn_forward": (0.02, 0.10),
    "distance_noise": (0.01, 0.10),
    "turn_noise": (0.01, 0.10),
    "heading_noise_deg": (0.0, 2.0),
    "near_depth": (0.25, 0.75),
    "line_range": (3.0, 6.0, 8.0),
    "landmark_range": (3.0, 6.0, 8.0),
    "ray_fan": ("circle",),
    "endpoint_jitter": (0.01, 0.10),
    "hole_placement": ("independent",),  # = the first guess itself
    "hole_count": ("per-line",),
    "merge_collinear": (True,),
    "noise_redraw": ("episode",),
    "step_limit": (200, 1000),
    "reward_collision": (-0.25, -4.0),
    "grlpr_step": ("each",),
    "transfer_source_rho": (1, 10),
}
"""Levels of the one-at-a-time sweeps (the base's own value is left out)."""

RANDOM_SIZE = 40
RANDOM_SEED = 20261215
COMBINED_SIZES = (2, 3, 4, 6, 8, 99)  # 99: every improving dimension
CONTINUOUS = {  # field: (low, high, log scale)
    "forward_step": (0.10, 0.25, False), "turn_angle_deg": (5.0, 25.0, False),
    "turn_forward": (0.02, 0.10, False), "distance_noise": (0.01, 0.10, False),
    "turn_noise": (0.01, 0.10, False), "heading_noise_deg": (0.0, 2.0, False),
    "near_depth": (0.25, 0.75, False), "line_range": (3.0, 8.0, False),
    "landmark_range": (3.0, 8.0, False), "endpoint_jitter": (0.01, 0.10, False),
    "step_limit": (200.0, 1000.0, False), "reward_collision": (0.25, 5.0, True),
}
CATEGORICAL: dict[str, tuple[Any, ...]] = {
    "ray_fan": ("front", "circle"), "hole_count": ("proportional", "per-line"),
    "merge_collinear": (False, True), "noise_redraw": ("step", "episode"),
    "grlpr_step": ("split", "each"), "transfer_source_rho": (None, 1, 10),
}


@dataclass(frozen=True)
class Candidate:
    """A reading of the study, its name and how it was made."""

    name: str
    reading: Reading
    part: str  # "oat", "random" or "combined"
    dimension: str = ""  # oat: the field moved ("" for the base)


def eligible(reading: Reading) -> bool:
    """May become the default: its noise model keeps the paper's stated mean number of pieces
    (holes apart). The others are screened for the atlas only."""
    return reading.hole_placement == "separate"


def _level_name(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    return "none" if value is None else str(value).lower()


def one_at_a_time() -> list[Candidate]:
    found = [Candidate("base", BASE, "oat")]
    for field, levels in OAT_LEVELS.items():
        for value in levels:
            name = f"oat-{field}-{_level_name(value)}"
            found.append(Candidate(name, with_values(BASE, **{field: value}), "oat", field))
    return found


def _round(field: str, value: float) -> Any:
    if field == "step_limit":
        return round(value)
    return round(value, 3 if field in ("distance_noise", "turn_noise", "endpoint_jitter",
                                       "turn_forward", "forward_step") else 2)


def random_design(size: int = RANDOM_SIZE, seed: int = RANDOM_SEED) -> list[Candidate]:
    """A Latin hypercube over the continuous fields, uniform categorical fields, holes apart."""
    rng = np.random.default_rng(seed)
    values: list[dict[str, Any]] = [{"hole_placement": "separate"} for _ in range(size)]
    for field, (low, high, log) in CONTINUOUS.items():
        strata = (rng.permutation(size) + rng.random(size)) / size  # one point per stratum
        for i, u in enumerate(strata):
            if log:
                x = math.exp(math.log(low) + u * (math.log(high) - math.log(low)))
                values[i][field] = -_round(field, x)
            else:
                values[i][field] = _round(field, low + u * (high - low))
    for field, levels in CATEGORICAL.items():
        picks = rng.integers(0, len(levels), size)
        for i, k in enumerate(picks):
            values[i][field] = levels[int(k)]
    return [Candidate(f"random-{i:02d}", Reading(**v), "random") for i, v in enumerate(values)]


def screen_design(scale: str = "full") -> list[Candidate]:
    """Rung 1's readings before the combined ones: one-at-a-time, then random."""
    if scale == "quick":  # the pipeline on a handful of readings (tests, smoke runs)
        oat = one_at_a_time()
        keep = {"base", "oat-turn_angle_deg-20", "oat-hole_placement-independent",
                "oat-merge_collinear-true"}
        return [c for c in oat if c.name in keep] + random_design(2)
    return one_at_a_time() + random_design()


def combined_readings(losses: dict[str, float], scale: str = "full") -> list[Candidate]:
    """The combined readings: the base with the best level of the k dimensions that improve
    the base's rung-1 loss most (the best level of a dimension: its lowest-loss level; a
    dimension improves when that loss is lower than the base's). Holes stay apart."""
    base_loss = losses["base"]
    best: dict[str, tuple[float, Any]] = {}
    for candidate in one_at_a_time():
        if not candidate.dimension or candidate.name not in losses:
            continue
        if candidate.dimension == "hole_placement":
            continue  # independent holes are not eligible
        value = getattr(candidate.reading, candidate.dimension)
        loss = losses[candidate.name]
        if candidate.dimension not in best or loss < best[candidate.dimension][0]:
            best[candidate.dimension] = (loss, value)
    improving = sorted((loss, d) for d, (loss, _) in best.items() if loss < base_loss)
    sizes = (2,) if scale == "quick" else COMBINED_SIZES
    found: list[Candidate] = []
    seen: set[int] = set()
    for k in sizes:
        dims = [d for _, d in improving[:k]]
        if len(dims) < 2 or len(dims) in seen:
            continue
        seen.add(len(dims))
        reading = with_values(BASE, **{d: best[d][1] for d in dims})
        found.append(Candidate(f"combined-{len(dims)}", reading, "combined"))
    return found
