"""Plane geometry on wall segments, compiled with numba.

Walls are rows ``(x0, y0, x1, y1)`` of a float64 array. Every function here is pure and
allocation-free, so the training loop can call it millions of times.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

EPS = 1e-12
"""Below this a cross product counts as zero (a wall seen edge-on, parallel lines)."""

MIN_PIECE = 1e-9
"""Visible pieces shorter than this (metres) are dropped."""


@njit(cache=True, inline="always")
def cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


@njit(cache=True)
def point_segment_distance2(
    px: float, py: float, x0: float, y0: float, x1: float, y1: float
) -> float:
    """Squared distance from point p to segment (x0, y0)-(x1, y1)."""
    dx, dy = x1 - x0, y1 - y0
    length2 = dx * dx + dy * dy
    t = 0.0
    if length2 > 0.0:
        t = ((px - x0) * dx + (py - y0) * dy) / length2
        t = min(1.0, max(0.0, t))
    ex, ey = x0 + t * dx - px, y0 + t * dy - py
    return ex * ex + ey * ey


@njit(cache=True)
def segments_intersect(
    ax0: float, ay0: float, ax1: float, ay1: float,
    bx0: float, by0: float, bx1: float, by1: float,
) -> bool:
    """Whether two segments share a point (touching included, collinear overlap included)."""
    d1 = cross(bx1 - bx0, by1 - by0, ax0 - bx0, ay0 - by0)
    d2 = cross(bx1 - bx0, by1 - by0, ax1 - bx0, ay1 - by0)
    d3 = cross(ax1 - ax0, ay1 - ay0, bx0 - ax0, by0 - ay0)
    d4 = cross(ax1 - ax0, ay1 - ay0, bx1 - ax0, by1 - ay0)
    if ((d1 > 0.0 and d2 < 0.0) or (d1 < 0.0 and d2 > 0.0)) and (
        (d3 > 0.0 and d4 < 0.0) or (d3 < 0.0 and d4 > 0.0)
    ):
        return True
    # touching or collinear: an endpoint lies on the other segment
    return (
        point_segment_distance2(ax0, ay0, bx0, by0, bx1, by1) == 0.0
        or point_segment_distance2(ax1, ay1, bx0, by0, bx1, by1) == 0.0
        or point_segment_distance2(bx0, by0, ax0, ay0, ax1, ay1) == 0.0
        or point_segment_distance2(bx1, by1, ax0, ay0, ax1, ay1) == 0.0
    )


@njit(cache=True)
def segment_segment_distance2(
    ax0: float, ay0: float, ax1: float, ay1: float,
    bx0: float, by0: float, bx1: float, by1: float,
) -> float:
    """Squared distance between two segments (0 when they intersect)."""
    if segments_intersect(ax0, ay0, ax1, ay1, bx0, by0, bx1, by1):
        return 0.0
    return min(
        min(
            point_segment_distance2(ax0, ay0, bx0, by0, bx1, by1),
            point_segment_distance2(ax1, ay1, bx0, by0, bx1, by1),
        ),
        min(
            point_segment_distance2(bx0, by0, ax0, ay0, ax1, ay1),
            point_segment_distance2(bx1, by1, ax0, ay0, ax1, ay1),
        ),
    )


@njit(cache=True)
def walls_near(
    px: float, py: float, radius: float, walls: np.ndarray, out: np.ndarray
) -> int:
    """Write the indices of walls within ``radius`` of p into ``out`` (ascending); return count."""
    count = 0
    r2 = radius * radius
    for i in range(walls.shape[0]):
        x0, y0, x1, y1 = walls[i, 0], walls[i, 1], walls[i, 2], walls[i, 3]
        # bounding-box rejection first: four comparisons reject most walls
        if min(x0, x1) - radius > px or max(x0, x1) + radius < px:
            continue
        if min(y0, y1) - radius > py or max(y0, y1) + radius < py:
            continue
        if point_segment_distance2(px, py, x0, y0, x1, y1) <= r2:
            out[count] = i
            count += 1
    return count


@njit(cache=True)
def ray_cast(
    ox: float, oy: float, dx: float, dy: float, max_range: float,
    walls: np.ndarray, candidates: np.ndarray, num_candidates: int,
) -> tuple[int, float]:
    """Nearest wall hit by the ray o + s d (d a unit vector, 0 <= s <= max_range).

    Returns ``(wall index, distance)``, or ``(-1, max_range)`` when nothing is hit. Ties
    (a ray through a shared corner) go to the lower wall index.
    """
    best, best_s = -1, max_range
    for k in range(num_candidates):
        i = candidates[k]
        x0, y0 = walls[i, 0], walls[i, 1]
        ex, ey = walls[i, 2] - x0, walls[i, 3] - y0
        denom = cross(dx, dy, ex, ey)
        if abs(denom) < EPS:
            continue
        wx, wy = x0 - ox, y0 - oy
        s = cross(wx, wy, ex, ey) / denom
        t = cross(wx, wy, dx, dy) / denom
        if s < 0.0 or t < 0.0 or t > 1.0:
            continue
        if s < best_s or (s == best_s and best >= 0 and i < best):
            best, best_s = i, s
    return best, best_s


@njit(cache=True)
def range_interval(
    ox: float, oy: float, radius: float, x0: float, y0: float, x1: float, y1: float
) -> tuple[float, float]:
    """Parameter interval [t0, t1] of the segment inside the disc; t0 >= t1 means empty."""
    dx, dy = x1 - x0, y1 - y0
    fx, fy = x0 - ox, y0 - oy
    a = dx * dx + dy * dy
    b = 2.0 * (fx * dx + fy * dy)
    c = fx * fx + fy * fy - radius * radius
    disc = b * b - 4.0 * a * c
    if a <= 0.0 or disc <= 0.0:
        return 1.0, 0.0
    root = math.sqrt(disc)
    t0 = max(0.0, (-b - root) / (2.0 * a))
    t1 = min(1.0, (-b + root) / (2.0 * a))
    return t0, t1


@njit(cache=True)
def shadow_interval(
    ox: float, oy: float, ax0: float, ay0: float, ax1: float, ay1: float,
    bx0: float, by0: float, bx1: float, by1: float, orient: float,
) -> tuple[float, float]:
    """The part of wall A (as a parameter interval) that wall B hides from the viewer o.

    B is clipped to the triangle (o, A0, A1) (Cyrus-Beck against its three edges); every
    point of that piece lies between o and A, so projecting its two ends centrally from o
    onto A gives the hidden interval. ``orient`` is the sign of cross(A0 - o, A1 - o).
    Returns (t0, t1) with t0 >= t1 when B hides nothing.
    """
    u_lo, u_hi = 0.0, 1.0
    ux, uy = bx1 - bx0, by1 - by0
    # the triangle's edges as (vertex, edge vector), oriented so that inside is >= 0; the
    # wall's own edge first: it rejects every occluder that lies behind the wall at once
    for e in range(3):
        if e == 0:
            vx, vy, ex, ey = ax0, ay0, ax1 - ax0, ay1 - ay0
        elif e == 1:
            vx, vy, ex, ey = ox, oy, ax0 - ox, ay0 - oy
        else:
            vx, vy, ex, ey = ax1, ay1, ox - ax1, oy - ay1
        f0 = orient * cross(ex, ey, bx0 - vx, by0 - vy)
        f1 = orient * cross(ex, ey, bx0 + ux - vx, by0 + uy - vy)
        if f0 < 0.0 and f1 < 0.0:
            return 1.0, 0.0
        if f0 < 0.0:
            u_lo = max(u_lo, f0 / (f0 - f1))
        elif f1 < 0.0:
            u_hi = min(u_hi, f0 / (f0 - f1))
        if u_lo > u_hi:
            return 1.0, 0.0
    dx, dy = ax1 - ax0, ay1 - ay0
    t_lo, t_hi = 1.0, 0.0
    for end in range(2):
        u = u_lo if end == 0 else u_hi
        qx, qy = bx0 + u * ux - ox, by0 + u * uy - oy
        denom = cross(qx, qy, dx, dy)
        if abs(denom) < EPS:
            # q is at the viewer (the robot stands on B) or B's piece is seen edge-on
            continue
        t = cross(ax0 - ox, ay0 - oy, qx, qy) / denom
        t_lo = min(t_lo, t)
        t_hi = max(t_hi, t)
    return max(0.0, t_lo), min(1.0, t_hi)


@njit(cache=True)
def visible_intervals(
    ox: float, oy: float, max_range: float, walls: np.ndarray,
    candidates: np.ndarray, num_candidates: int,
    out_wall: np.ndarray, out_t0: np.ndarray, out_t1: np.ndarray,
    scratch: np.ndarray,
) -> int:
    """What a range finder at o sees of the walls: parts within range that no nearer wall hides.

    Writes visible pieces as (wall index, t0, t1), ordered by wall index then t, into the
    ``out_*`` arrays and returns their count (capped at the arrays' length). ``scratch`` is
    a (num_walls, 2) float64 work array for the hidden intervals of one wall.
    """
    count = 0
    for ka in range(num_candidates):
        a = candidates[ka]
        ax0, ay0, ax1, ay1 = walls[a, 0], walls[a, 1], walls[a, 2], walls[a, 3]
        orient = cross(ax0 - ox, ay0 - oy, ax1 - ox, ay1 - oy)
        if abs(orient) < EPS:
            continue  # seen edge-on
        orient = 1.0 if orient > 0.0 else -1.0
        t_start, t_end = range_interval(ox, oy, max_range, ax0, ay0, ax1, ay1)
        if t_start >= t_end:
            continue
        length = math.sqrt((ax1 - ax0) ** 2 + (ay1 - ay0) ** 2)
        min_t = MIN_PIECE / length
        num_hidden = 0
        for kb in range(num_candidates):
            b = candidates[kb]
            if b == a:
                continue
            h0, h1 = shadow_interval(
                ox, oy, ax0, ay0, ax1, ay1,
                walls[b, 0], walls[b, 1], walls[b, 2], walls[b, 3], orient,
            )
            # a sliver below MIN_PIECE (an occluder touching A from behind, rounded) hides nothing
            if h1 - h0 > min_t and h1 > t_start and h0 < t_end:
                # insertion sort by start: few intervals per wall
                j = num_hidden
                while j > 0 and scratch[j - 1, 0] > h0:
                    scratch[j, 0] = scratch[j - 1, 0]
                    scratch[j, 1] = scratch[j - 1, 1]
                    j -= 1
                scratch[j, 0] = h0
                scratch[j, 1] = h1
                num_hidden += 1
        count = subtract_intervals(a, t_start, t_end, scratch, num_hidden, min_t,
                                   out_wall, out_t0, out_t1, count)
    return count


@njit(cache=True)
def subtract_intervals(
    wall: int, t_start: float, t_end: float, cuts: np.ndarray, num_cuts: int, min_t: float,
    out_wall: np.ndarray, out_t0: np.ndarray, out_t1: np.ndarray, count: int,
) -> int:
    """Append [t_start, t_end] minus the ``cuts`` (rows (t0, t1) sorted by t0) to ``out_*``.

    Pieces not longer than ``min_t`` are dropped; returns the new count (capped at the
    arrays' length). Used for occlusion (the cuts are shadows) and for rho holes.
    """
    capacity = out_wall.shape[0]
    cursor = t_start
    for j in range(num_cuts + 1):
        if j < num_cuts:
            gap_end = min(cuts[j, 0], t_end)
            next_cursor = max(cursor, cuts[j, 1])
        else:
            gap_end = t_end
            next_cursor = t_end
        if gap_end - cursor > min_t and count < capacity:
            out_wall[count] = wall
            out_t0[count] = cursor
            out_t1[count] = gap_end
            count += 1
        cursor = next_cursor
        if cursor >= t_end:
            break
    return count


@njit(cache=True)
def point_in_polygon(px: float, py: float, polygon: np.ndarray) -> bool:
    """Even-odd rule; ``polygon`` is (m, 2), not closed."""
    inside = False
    m = polygon.shape[0]
    j = m - 1
    for i in range(m):
        xi, yi = polygon[i, 0], polygon[i, 1]
        xj, yj = polygon[j, 0], polygon[j, 1]
        if (yi > py) != (yj > py):
            x_cross = xi + (py - yi) * (xj - xi) / (yj - yi)
            if px < x_cross:
                inside = not inside
        j = i
    return inside
