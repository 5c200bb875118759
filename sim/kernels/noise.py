"""The line-detection noise model of Section 4.1, compiled with numba.

rho noise: each wall gets ``k`` holes of ``hole_width`` per ``hole_unit_length`` of its length,
``k`` uniform in {0, ..., rho + 1} (our reading, see the notes: it gives the paper's average
of (rho + 1) / 2 + 1 pieces per 5 m). The count for a wall of length L is
``floor(k * L / unit + u)``, u uniform in [0, 1) (stochastic rounding, [choice]); hole centres
are uniform along the wall. The visible pieces of a wall minus its holes are the detected
pieces; each piece's two endpoints then move up to ``endpoint_jitter`` in a uniformly random
direction, and finally every piece is prolonged by ``prolongation`` at both ends.

Holes are stored per wall as parameter intervals along it, so a hole costs a comparison,
not a new segment for every other test.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.kernels.geometry import MIN_PIECE, subtract_intervals


def max_holes_per_wall(walls: np.ndarray, rho: int, unit_length: float) -> int:
    """Capacity needed for one wall's holes at noise level ``rho``."""
    if rho < 0 or walls.shape[0] == 0:
        return 1
    lengths = np.hypot(walls[:, 2] - walls[:, 0], walls[:, 3] - walls[:, 1])
    return math.ceil((rho + 1) * float(lengths.max()) / unit_length) + 1


@njit(cache=True)
def draw_holes(
    rng: np.random.Generator, walls: np.ndarray, indices: np.ndarray, num_indices: int,
    rho: int, hole_width: float, unit_length: float,
    holes: np.ndarray, hole_count: np.ndarray,
) -> None:
    """Draw the holes of the walls ``indices[:num_indices]`` into ``holes[wall, :count]``.

    ``holes`` is (num_walls, capacity, 2): start and end parameter of each hole, sorted by
    start. Walls not listed keep what they had.
    """
    capacity = holes.shape[1]
    for k in range(num_indices):
        w = indices[k]
        length = math.sqrt((walls[w, 2] - walls[w, 0]) ** 2 + (walls[w, 3] - walls[w, 1]) ** 2)
        per_unit = rng.integers(0, rho + 2)
        n = math.floor(per_unit * length / unit_length + rng.random())
        n = min(n, capacity)
        half = 0.5 * hole_width / length
        for j in range(n):
            centre = rng.random()
            # insertion sort by start
            i = j
            while i > 0 and holes[w, i - 1, 0] > centre - half:
                holes[w, i, 0] = holes[w, i - 1, 0]
                holes[w, i, 1] = holes[w, i - 1, 1]
                i -= 1
            holes[w, i, 0] = centre - half
            holes[w, i, 1] = centre + half
        hole_count[w] = n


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
