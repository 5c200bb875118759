"""numba kernels for psi_r: the tau and tau' bits of the detected line segments.

The regions are those of ``rlpr/regions.py`` (robot frame, +y heading, +x right, box
``[-r, r]^2``, closed sets, R1..R8 unbounded). The kernel never builds polygons:

* tau'(pair) = "one segment meets both regions of a neighbour pair". The union of each pair is
  convex, so the part of a segment inside it is one interval, and both closed regions meet
  that interval only if the interval meets their common boundary. So tau' is a segment-vs-ray
  test against that boundary ray: the rays ``y = +-r`` and ``x = +-r`` leaving the box corners
  outwards (and, for the split variant, the diagonals ``y = x``, ``y = -x`` from the front
  corners). Four line crossings per segment give all six tau' bits of Eq. (1).
* tau(R9..R13) = the segment meets an axis-aligned box: Liang-Barsky slab clipping, after one
  bounding-box reject against the union of the near boxes (most walls are far away).

Bit order as in ``rlpr.regions.bit_labels`` and ``docs/architecture.md``.

:func:`rlpr_code_by_wall` is a what-if, **not the paper's** Eq. (1): tau' by wall identity
(``rlpr.regions.TauPrime``), used to measure what the hole flips of tau' cost an Eq. (5)
policy (``rlpr-lab reproduce eq5-cause``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Bit positions of the boundary rays, (eq1, split). Ray names: side of the box, then which way.
_EQ1_TAU_BITS = 6
_SPLIT_TAU_BITS = 8

_INF = np.inf
# The ring regions as closed boxes in units of r (xmin, xmax, ymin, ymax; unbounded sides
# infinite) and a diagonal half-plane (0 none, 1 y <= x, 2 y >= x, 3 y >= -x, 4 y <= -x), in
# the order of rlpr.regions.RING_EQ1 / RING_SPLIT; the what-if's tau' (rlpr_code_by_wall) only.
_RING_EQ1 = np.array([
    (1.0, _INF, -_INF, -1.0, 0), (1.0, _INF, -1.0, 1.0, 0), (1.0, _INF, 1.0, _INF, 0),
    (-1.0, 1.0, 1.0, _INF, 0), (-_INF, -1.0, 1.0, _INF, 0), (-_INF, -1.0, -1.0, 1.0, 0),
    (-_INF, -1.0, -_INF, -1.0, 0), (-1.0, 1.0, -_INF, -1.0, 0)])
_RING_SPLIT = np.array([
    (1.0, _INF, -_INF, -1.0, 0), (1.0, _INF, -1.0, 1.0, 0), (1.0, _INF, 1.0, _INF, 1),
    (1.0, _INF, 1.0, _INF, 2), (-1.0, 1.0, 1.0, _INF, 0), (-_INF, -1.0, 1.0, _INF, 3),
    (-_INF, -1.0, 1.0, _INF, 4), (-_INF, -1.0, -1.0, 1.0, 0), (-_INF, -1.0, -_INF, -1.0, 0),
    (-1.0, 1.0, -_INF, -1.0, 0)])


@njit(cache=True, inline="always")
def _slab(p0: float, d: float, low: float, high: float, t0: float,
          t1: float) -> tuple[float, float]:
    """[t0, t1] narrowed to where ``p0 + t d`` lies in [low, high] (empty: t0 > t1)."""
    if d == 0.0:
        return (t0, t1) if low <= p0 <= high else (1.0, 0.0)
    ta = (low - p0) / d
    tb = (high - p0) / d
    if ta > tb:
        ta, tb = tb, ta
    return max(t0, ta), min(t1, tb)


@njit(cache=True)
def _hits_box(
    x0: float, y0: float, dx: float, dy: float, xmin: float, xmax: float, ymin: float, ymax: float
) -> bool:
    """Does the segment ``p0 + t (dx, dy)``, t in [0, 1], meet the closed box? (Liang-Barsky)"""
    t0, t1 = _slab(x0, dx, xmin, xmax, 0.0, 1.0)
    if t0 > t1:
        return False
    t0, t1 = _slab(y0, dy, ymin, ymax, t0, t1)
    return t0 <= t1


@njit(cache=True)
def _crossing(a0: float, a1: float, b0: float, b1: float) -> tuple[bool, float, float]:
    """Where the segment crosses the line ``a = 0``, given ``a`` at both ends and another
    coordinate ``b`` at both ends: (crosses, lowest b on the line, highest b on the line).
    A segment lying on the line gives its whole b range."""
    if (a0 > 0.0 and a1 > 0.0) or (a0 < 0.0 and a1 < 0.0):
        return False, 0.0, 0.0
    if a0 == a1:  # both zero: the segment lies on the line
        return True, min(b0, b1), max(b0, b1)
    b = b0 + (b1 - b0) * (a0 / (a0 - a1))
    return True, b, b


@njit(cache=True)
def segment_bits(
    x0: float, y0: float, x1: float, y1: float, split: bool, r: float, d: float
) -> np.int64:
    """psi_r bits that one segment ``(x0, y0)-(x1, y1)`` sets on its own."""
    bits = np.int64(0)
    # Bit positions: eq1 0..5 / split 0,1,3,4,6,7 for the axis rays, split 2 and 5 diagonals.
    b_r1, b_r2, b_r3, b_r4, b_r5, b_r6 = 0, 1, 2, 3, 4, 5
    near = _EQ1_TAU_BITS
    if split:
        b_r3, b_r4, b_r5, b_r6 = 3, 4, 6, 7
        near = _SPLIT_TAU_BITS
    # y = -r: R1|R2 for x >= r, R6|R7 for x <= -r.
    hit, lo, hi = _crossing(y0 + r, y1 + r, x0, x1)
    if hit:
        if hi >= r:
            bits |= np.int64(1) << b_r1
        if lo <= -r:
            bits |= np.int64(1) << b_r6
    # y = r: R2|R3 for x >= r, R5|R6 for x <= -r.
    hit, lo, hi = _crossing(y0 - r, y1 - r, x0, x1)
    if hit:
        if hi >= r:
            bits |= np.int64(1) << b_r2
        if lo <= -r:
            bits |= np.int64(1) << b_r5
    # x = r: R3|R4 for y >= r.
    hit, lo, hi = _crossing(x0 - r, x1 - r, y0, y1)
    if hit and hi >= r:
        bits |= np.int64(1) << b_r3
    # x = -r: R4|R5 for y >= r.
    hit, lo, hi = _crossing(x0 + r, x1 + r, y0, y1)
    if hit and hi >= r:
        bits |= np.int64(1) << b_r4
    if split:
        # y = x from (r, r): R3a|R3b for x >= r; y = -x from (-r, r): R5b|R5a for x <= -r.
        hit, lo, hi = _crossing(y0 - x0, y1 - x1, x0, x1)
        if hit and hi >= r:
            bits |= np.int64(1) << 2
        hit, lo, hi = _crossing(y0 + x0, y1 + x1, x0, x1)
        if hit and lo <= -r:
            bits |= np.int64(1) << 5
    # Near boxes, inside [-r-d, r+d] x [-r, r+d].
    e = r + d
    if max(x0, x1) < -e or min(x0, x1) > e or max(y0, y1) < -r or min(y0, y1) > e:
        return bits
    dx = x1 - x0
    dy = y1 - y0
    if _hits_box(x0, y0, dx, dy, r, e, -r, r):
        bits |= np.int64(1) << near  # R9 right
    if _hits_box(x0, y0, dx, dy, r, e, r, e):
        bits |= np.int64(1) << (near + 1)  # R10 front-right
    if _hits_box(x0, y0, dx, dy, -r, r, r, e):
        bits |= np.int64(1) << (near + 2)  # R11 front
    if _hits_box(x0, y0, dx, dy, -e, -r, r, e):
        bits |= np.int64(1) << (near + 3)  # R12 front-left
    if _hits_box(x0, y0, dx, dy, -e, -r, -r, r):
        bits |= np.int64(1) << (near + 4)  # R13 left
    return bits


@njit(cache=True)
def rlpr_code(
    lines: np.ndarray, num_lines: int, split: bool, box_half_size: float, near_depth: float
) -> np.int64:
    """psi_r of the first ``num_lines`` rows ``(x0, y0, x1, y1)`` of ``lines`` (robot frame),
    as an integer with bit k = ``1 << k`` (Eq. (1) if not ``split``, else Fig. 2c)."""
    code = np.int64(0)
    n = min(num_lines, lines.shape[0])
    for i in range(n):
        code |= segment_bits(
            lines[i, 0], lines[i, 1], lines[i, 2], lines[i, 3], split, box_half_size, near_depth
        )
    return code


@njit(cache=True)
def segment_codes(
    lines: np.ndarray, num_lines: int, split: bool, box_half_size: float, near_depth: float
) -> np.ndarray:
    """The bits each segment sets on its own, ``(num_lines,) int64`` (for the visualiser:
    which wall lit which region). Their OR is :func:`rlpr_code`."""
    n = min(num_lines, lines.shape[0])
    out = np.zeros(n, dtype=np.int64)
    for i in range(n):
        out[i] = segment_bits(
            lines[i, 0], lines[i, 1], lines[i, 2], lines[i, 3], split, box_half_size, near_depth
        )
    return out


@njit(cache=True, inline="always")
def _below(p0: float, d: float, bound: float, t0: float, t1: float) -> tuple[float, float]:
    """[t0, t1] narrowed to where ``p0 + t d <= bound`` (empty: t0 > t1)."""
    if d == 0.0:
        return (t0, t1) if p0 <= bound else (1.0, 0.0)
    t = (bound - p0) / d
    return (t0, min(t1, t)) if d > 0.0 else (max(t0, t), t1)


@njit(cache=True)
def ring_regions(x0: float, y0: float, x1: float, y1: float, split: bool,
                 r: float) -> np.int64:
    """Which ring regions the segment meets: bit j = ``rlpr.regions.ring_names(variant)[j]``
    (closed, unbounded regions; Liang-Barsky against each region's box and diagonal)."""
    ring = _RING_SPLIT if split else _RING_EQ1
    dx, dy = x1 - x0, y1 - y0
    mask = np.int64(0)
    for j in range(ring.shape[0]):
        t0, t1 = _slab(x0, dx, ring[j, 0] * r, ring[j, 1] * r, 0.0, 1.0)
        t0, t1 = _slab(y0, dy, ring[j, 2] * r, ring[j, 3] * r, t0, t1)
        diagonal = int(ring[j, 4])
        if diagonal == 1:
            t0, t1 = _below(y0 - x0, dy - dx, 0.0, t0, t1)
        elif diagonal == 2:
            t0, t1 = _below(x0 - y0, dx - dy, 0.0, t0, t1)
        elif diagonal == 3:
            t0, t1 = _below(-x0 - y0, -dx - dy, 0.0, t0, t1)
        elif diagonal == 4:
            t0, t1 = _below(x0 + y0, dx + dy, 0.0, t0, t1)
        if t0 <= t1:
            mask |= np.int64(1) << j
    return mask


@njit(cache=True)
def rlpr_code_by_wall(
    lines: np.ndarray, line_ids: np.ndarray, num_lines: int, split: bool,
    box_half_size: float, near_depth: float,
) -> np.int64:
    """psi_r with tau' **by wall identity**: a what-if, not the paper's Eq. (1).

    tau'(i) is set when the detected pieces of one wall (``line_ids[k]``, the wall or line of
    collinear walls each row of ``lines`` comes from, ``rlpr.episodes.detected_line_ids``)
    together meet both R(i+1) and R(i), not only when one single piece does. A hole at the
    crossing point of a border then no longer clears the bit: the what-if removes the hole
    flips of tau' and nothing else. The near bits tau(R9..R13) are the paper's, and every bit
    :func:`rlpr_code` sets is set here too; with perfect lines (one piece per visible wall)
    the two codes are equal. The plain twin is ``rlpr.reference.reference_rlpr_code_by_wall``.
    """
    n = min(num_lines, lines.shape[0], line_ids.shape[0])
    code = np.int64(0)
    ids = np.empty(n, np.int64)
    masks = np.zeros(n, np.int64)
    walls = 0
    for i in range(n):
        x0, y0, x1, y1 = lines[i, 0], lines[i, 1], lines[i, 2], lines[i, 3]
        code |= segment_bits(x0, y0, x1, y1, split, box_half_size, near_depth)
        j = 0
        while j < walls and ids[j] != line_ids[i]:
            j += 1
        if j == walls:
            ids[j] = line_ids[i]
            walls += 1
        masks[j] |= ring_regions(x0, y0, x1, y1, split, box_half_size)
    pairs = _SPLIT_TAU_BITS if split else _EQ1_TAU_BITS
    for j in range(walls):
        for k in range(pairs):  # tau' bit k: ring regions k and k + 1
            if (masks[j] >> k) & 1 and (masks[j] >> (k + 1)) & 1:
                code |= np.int64(1) << k
    return code
