"""Which walls a line detector sees as one line: chains of collinear walls that touch end to end.

A world cuts a long straight wall into several walls so that each piece is its own landmark
(``sim/worldgen.py``). A laser range finder knows nothing of landmark ids: its line detection
([12] in the paper) fits one line to the points of a straight wall, however many landmarks it
carries. With :attr:`~sim.config.SimConfig.merge_collinear` on, the noise model of Section 4.1
(holes, endpoint relocation, prolongation) therefore applies to these *lines*, not to the
walls; landmark scans still report the walls.

:func:`collinear_chains` finds the lines once per world (plain numpy, not a kernel): two walls
belong to one line when they share an end point (within :data:`JOINT_TOLERANCE`) and point
the same or the opposite way (within :data:`PARALLEL_TOLERANCE`). Each wall maps to a
parameter interval of its line, ``t = span[w, 0] + u (span[w, 1] - span[w, 0])`` for the
wall's own parameter ``u`` in [0, 1].
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

JOINT_TOLERANCE = 1e-6
"""End points closer than this (m) are one joint."""
PARALLEL_TOLERANCE = 1e-9
"""|sin| of the angle between two walls below which they are collinear at a joint."""


class Chains(NamedTuple):
    """The lines of a world's walls."""

    lines: np.ndarray  # (m, 4) float64 (x0, y0, x1, y1) of each line
    line_of_wall: np.ndarray  # (n,) int64
    span: np.ndarray  # (n, 2) float64 the wall's start and end as parameters of its line


def _find(parent: list[int], i: int) -> int:
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


def _joined_pairs(walls: np.ndarray) -> list[tuple[int, int]]:
    """Pairs of walls that share an end point and are collinear there."""
    ends = walls.reshape(-1, 2)  # row 2 w + e: end e of wall w
    direction = walls[:, 2:] - walls[:, :2]
    unit = direction / np.linalg.norm(direction, axis=1, keepdims=True)
    order = np.lexsort((ends[:, 1], ends[:, 0]))
    pairs = []
    for i, a in enumerate(order):  # neighbours in x order within the tolerance
        for b in order[i + 1:]:
            if ends[b, 0] - ends[a, 0] > JOINT_TOLERANCE:
                break
            if abs(ends[b, 1] - ends[a, 1]) > JOINT_TOLERANCE:
                continue
            wa, wb = int(a) // 2, int(b) // 2
            if wa == wb:
                continue
            sine = unit[wa, 0] * unit[wb, 1] - unit[wa, 1] * unit[wb, 0]
            if abs(sine) <= PARALLEL_TOLERANCE:
                pairs.append((wa, wb))
    return pairs


def collinear_chains(walls: np.ndarray) -> Chains:
    """The lines of ``walls`` (n, 4): every chain of collinear walls joined end to end."""
    walls = np.asarray(walls, dtype=np.float64).reshape(-1, 4)
    n = walls.shape[0]
    parent = list(range(n))
    for a, b in _joined_pairs(walls):
        parent[_find(parent, a)] = _find(parent, b)
    roots = [_find(parent, i) for i in range(n)]
    index: dict[int, int] = {}
    line_of_wall = np.array([index.setdefault(r, len(index)) for r in roots], dtype=np.int64)
    lines = np.zeros((len(index), 4))
    span = np.zeros((n, 2))
    for line in range(len(index)):
        members = np.flatnonzero(line_of_wall == line)
        first = walls[members[0]]
        origin = first[:2]
        axis = (first[2:] - first[:2]) / np.hypot(*(first[2:] - first[:2]))
        s = (walls[members].reshape(-1, 2, 2) - origin) @ axis  # (k, 2) positions of the ends
        lo, hi = float(s.min()), float(s.max())
        lines[line] = (*(origin + lo * axis), *(origin + hi * axis))
        span[members] = (s - lo) / (hi - lo)
    return Chains(lines, line_of_wall, span)
