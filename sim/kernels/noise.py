"""The line-detection noise model of Section 4.1, compiled with numba.

rho noise: each wall (or, with ``merge_collinear``, each line of collinear walls joined end to
end, ``sim/lines.py``) gets holes of ``hole_width``: ``k`` uniform in {0, ..., rho + 1} (our
reading, see the notes: it gives the paper's average of (rho + 1) / 2 + 1 pieces per 5 m) per
``hole_unit_length`` of its length, ``floor(k * L / unit + u)`` with u uniform in [0, 1)
(stochastic rounding), or ``k`` per line whatever its length ([choice] ``hole_count``). Hole
centres are uniform along the wall and may overlap, or the holes lie apart inside it
([choice] ``hole_placement``). The visible pieces of a wall minus its holes are the detected
pieces; each piece's two endpoints then move up to ``endpoint_jitter`` in a uniformly random
direction, and finally every piece is prolonged by ``prolongation`` at both ends.

Holes are stored per wall as parameter intervals along it, so a hole costs a comparison,
not a new segment for every other test.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.config import SimParams
from sim.kernels.geometry import MIN_PIECE, subtract_intervals


def max_holes_per_wall(walls: np.ndarray, rho: int, unit_length: float) -> int:
    """Capacity needed for the holes of one wall or line at noise level ``rho``.

    ``walls`` are the longest things that get holes (the lines of ``sim/lines.py`` when
    collinear walls merge); enough for both count modes (proportional and per line).
    """
    if rho < 0 or walls.shape[0] == 0:
        return 1
    lengths = np.hypot(walls[:, 2] - walls[:, 0], walls[:, 3] - walls[:, 1])
    return max(math.ceil((rho + 1) * float(lengths.max()) / unit_length), rho + 1) + 1


@njit(cache=True)
def hole_count(rng: np.random.Generator, length: float, params: SimParams, capacity: int) -> int:
    """How many holes one wall (or line) of ``length`` gets: ``k`` uniform in {0..rho+1} per
    ``hole_unit_length`` (proportional, stochastic rounding) or per line; separate holes are
    capped at what fits with room between them."""
    per_unit = int(rng.integers(0, params.rho + 2))
    if params.holes_per_line:
        n = per_unit
    else:
        n = math.floor(per_unit * length / params.hole_unit_length + rng.random())
    if params.holes_separate:
        n = min(n, max(0, math.floor(length / params.hole_width) - 1))
    return min(n, capacity)


@njit(cache=True)
def _insert_hole(holes: np.ndarray, w: int, j: int, start: float, end: float) -> None:
    """Insert (start, end) into ``holes[w, :j]`` (sorted by start)."""
    i = j
    while i > 0 and holes[w, i - 1, 0] > start:
        holes[w, i, 0] = holes[w, i - 1, 0]
        holes[w, i, 1] = holes[w, i - 1, 1]
        i -= 1
    holes[w, i, 0] = start
    holes[w, i, 1] = end


@njit(cache=True)
def draw_holes(
    rng: np.random.Generator, walls: np.ndarray, indices: np.ndarray, num_indices: int,
    params: SimParams, holes: np.ndarray, hole_count_out: np.ndarray,
) -> None:
    """Draw the holes of the walls (or lines) ``indices[:num_indices]`` into
    ``holes[wall, :count]``.

    ``holes`` is (num_walls, capacity, 2): start and end parameter of each hole, sorted by
    start. Walls not listed keep what they had. Independent holes have uniform centres and may
    overlap or reach past an end; separate holes lie inside the wall, apart from each other:
    n hole starts are n sorted uniforms on [0, L - n w] shifted by i w (every such
    arrangement equally likely), so a wall with n holes is always n + 1 pieces.
    """
    capacity = holes.shape[1]
    width = params.hole_width
    for k in range(num_indices):
        w = indices[k]
        length = math.sqrt((walls[w, 2] - walls[w, 0]) ** 2 + (walls[w, 3] - walls[w, 1]) ** 2)
        n = hole_count(rng, length, params, capacity)
        half = 0.5 * width / length
        for j in range(n):
            if params.holes_separate:
                start = rng.random() * (1.0 - n * width / length)
                _insert_hole(holes, w, j, start, start + 2.0 * half)
            else:
                centre = rng.random()
                _insert_hole(holes, w, j, centre - half, centre + half)
        if params.holes_separate:
            for j in range(n):  # the i-th smallest start moves past the i holes before it
                holes[w, j, 0] += j * 2.0 * half
                holes[w, j, 1] += j * 2.0 * half
        hole_count_out[w] = n


@njit(cache=True)
def merge_into_lines(
    line_of_wall: np.ndarray, span: np.ndarray, vis_wall: np.ndarray, vis_t0: np.ndarray,
    vis_t1: np.ndarray, num_visible: int, out_line: np.ndarray, out_t0: np.ndarray,
    out_t1: np.ndarray, tolerance: np.ndarray,
) -> int:
    """Visible wall intervals as intervals of their lines, sorted, touching ones merged.

    ``tolerance[line]`` is the parameter gap (one JOINT_TOLERANCE) below which two intervals of
    a line touch. Returns the number of merged intervals.
    """
    n = 0
    for v in range(num_visible):
        w = vis_wall[v]
        a = span[w, 0] + vis_t0[v] * (span[w, 1] - span[w, 0])
        b = span[w, 0] + vis_t1[v] * (span[w, 1] - span[w, 0])
        lo, hi, line = min(a, b), max(a, b), line_of_wall[w]
        i = n  # insertion sort by (line, start)
        while i > 0 and (out_line[i - 1] > line or (out_line[i - 1] == line
                                                    and out_t0[i - 1] > lo)):
            out_line[i], out_t0[i], out_t1[i] = out_line[i - 1], out_t0[i - 1], out_t1[i - 1]
            i -= 1
        out_line[i], out_t0[i], out_t1[i] = line, lo, hi
        n += 1
    merged = 0
    for i in range(n):
        if (merged > 0 and out_line[merged - 1] == out_line[i]
                and out_t0[i] <= out_t1[merged - 1] + tolerance[out_line[i]]):
            out_t1[merged - 1] = max(out_t1[merged - 1], out_t1[i])
            continue
        out_line[merged], out_t0[merged], out_t1[merged] = out_line[i], out_t0[i], out_t1[i]
        merged += 1
    return merged


@njit(cache=True)
def cut_holes(
    walls: np.ndarray, vis_wall: np.ndarray, vis_t0: np.ndarray, vis_t1: np.ndarray,
    num_visible: int, holes: np.ndarray, hole_count: np.ndarray,
    out_wall: np.ndarray, out_t0: np.ndarray, out_t1: np.ndarray,
) -> int:
    """Visible intervals minus the holes of their wall; keeps the (wall, t) order."""
    count = 0
    for v in range(num_visible):
        w = vis_wall[v]
        length = math.sqrt((walls[w, 2] - walls[w, 0]) ** 2 + (walls[w, 3] - walls[w, 1]) ** 2)
        count = subtract_intervals(w, vis_t0[v], vis_t1[v], holes[w], hole_count[w],
                                   MIN_PIECE / length, out_wall, out_t0, out_t1, count)
    return count


@njit(cache=True)
def draw_jitter(rng: np.random.Generator, num_pieces: int, jitter: np.ndarray) -> None:
    """Uniform numbers for the endpoint moves: per piece (r0, phi0, r1, phi1) in [0, 1)."""
    for p in range(min(num_pieces, jitter.shape[0])):
        for j in range(4):
            jitter[p, j] = rng.random()


@njit(cache=True)
def pieces_to_lines(
    walls: np.ndarray, piece_wall: np.ndarray, piece_t0: np.ndarray, piece_t1: np.ndarray,
    num_pieces: int, jitter: np.ndarray, jitter_size: float, prolongation: float,
    out_world: np.ndarray,
) -> int:
    """World-frame segments of the pieces: jittered endpoints, then prolongation."""
    n = min(num_pieces, out_world.shape[0])
    for p in range(n):
        w = piece_wall[p]
        x0, y0 = walls[w, 0], walls[w, 1]
        dx, dy = walls[w, 2] - x0, walls[w, 3] - y0
        ax, ay = x0 + piece_t0[p] * dx, y0 + piece_t0[p] * dy
        bx, by = x0 + piece_t1[p] * dx, y0 + piece_t1[p] * dy
        if jitter_size > 0.0:
            r0, phi0 = jitter_size * jitter[p, 0], 2.0 * math.pi * jitter[p, 1]
            r1, phi1 = jitter_size * jitter[p, 2], 2.0 * math.pi * jitter[p, 3]
            ax += r0 * math.cos(phi0)
            ay += r0 * math.sin(phi0)
            bx += r1 * math.cos(phi1)
            by += r1 * math.sin(phi1)
        if prolongation > 0.0:
            ux, uy = bx - ax, by - ay
            norm = math.sqrt(ux * ux + uy * uy)
            if norm > 0.0:
                ux, uy = ux / norm * prolongation, uy / norm * prolongation
                ax, ay, bx, by = ax - ux, ay - uy, bx + ux, by + uy
        out_world[p, 0], out_world[p, 1], out_world[p, 2], out_world[p, 3] = ax, ay, bx, by
    return n
