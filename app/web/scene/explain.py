"""What a bit of psi_r or an RLPR region means right now, and which detected pieces set a bit.

Pure functions of plain values (the "Explore by hand" readout and its scene highlight,
``app.web.teaching.explore``). Which piece sets a bit is asked of the kernel itself: piece i sets
bit k when ``rlpr_code`` of that one piece has bit k (tau' needs one single segment to span both
regions, so a bit is on exactly when some piece sets it alone).
"""

from __future__ import annotations

import numpy as np
import shapely

from rlpr.kernels import rlpr_code
from rlpr.regions import (
    DESCRIPTIONS,
    NEAR,
    RegionConfig,
    Variant,
    bit_labels,
    num_tau_prime_bits,
    regions,
    tau_prime_pairs,
)


def bit_regions(variant: Variant, bit: int) -> tuple[str, ...]:
    """The region(s) bit ``bit`` is about: both of a tau' pair (R(i+1), R(i)), or one near
    region."""
    pairs = tau_prime_pairs(variant)
    if bit < len(pairs):
        return pairs[bit]
    return (NEAR[bit - len(pairs)],)


def region_bits(variant: Variant, name: str) -> list[int]:
    """The bits a region takes part in (a ring region in up to two tau' pairs, a near
    region in its tau bit)."""
    return [k for k in range(len(bit_labels(variant))) if name in bit_regions(variant, k)]


def pieces_setting_bit(lines_robot: np.ndarray, variant: Variant, bit: int,
                       box_half_size: float, near_depth: float) -> np.ndarray:
    """(n,) bool: which detected pieces (robot frame rows x0, y0, x1, y1) set ``bit`` alone."""
    lines = np.ascontiguousarray(lines_robot, dtype=np.float64).reshape(-1, 4)
    split = variant == "split"
    return np.array([bool(int(rlpr_code(lines[i:i + 1], 1, split, box_half_size,
                                        near_depth)) >> bit & 1)
                     for i in range(len(lines))], dtype=bool)


def region_at(variant: Variant, config: RegionConfig, x: float, y: float) -> str | None:
    """The region drawn at robot-frame point (x, y): a near region before the ring region
    it is part of; None inside the robot's box or beyond the drawn extent."""
    point = shapely.Point(x, y)
    found = [r for r in regions(variant, config) if shapely.Polygon(r.vertices).covers(point)]
    if not found:
        return None
    near = [r for r in found if r.kind == "near"]
    return (near or found)[0].name


def describe_bit(variant: Variant, bit: int, rlpr: int, setting: int, pieces: int) -> str:
    """Markdown: the bit, its value, its region(s), the pieces that set it."""
    label = bit_labels(variant)[bit]
    on = bool(rlpr >> bit & 1)
    where = bit_regions(variant, bit)
    if bit < num_tau_prime_bits(variant):
        meaning = (f"one single detected piece spans from {where[0]} "
                   f"({DESCRIPTIONS[where[0]]}) into {where[1]} ({DESCRIPTIONS[where[1]]})")
    else:
        meaning = f"some detected piece lies in {where[0]} ({DESCRIPTIONS[where[0]]})"
    if on:
        by = f"set by **{setting}** of the {pieces} detected pieces (drawn magenta)"
    else:
        by = f"none of the {pieces} detected pieces sets it"
    return (f"**bit {bit}: {label} = {int(on)}**: 1 when {meaning}; {by}. "
            "Regions outlined in magenta.")


def describe_region(variant: Variant, name: str, rlpr: int) -> str:
    """Markdown: the region, what it is, its bits and their values now."""
    labels = bit_labels(variant)
    bits = ", ".join(f"bit {k} {labels[k]} = {rlpr >> k & 1}"
                     for k in region_bits(variant, name))
    kind = "near region" if name in NEAR else "ring region"
    return f"**{name}** ({DESCRIPTIONS[name]}, {kind}): {bits or 'no bit of its own'}."
