"""What the numba kernels see of a world: plain numpy arrays in a named tuple."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from sim.world import World


class WorldArrays(NamedTuple):
    """A world as contiguous float64/int64 arrays (see docs/architecture.md)."""

    walls: np.ndarray  # (n, 4) rows (x0, y0, x1, y1), metres
    landmarks: np.ndarray  # (n,) landmark id of each wall, -1 = no landmark information
    goal: np.ndarray  # (m, 2) goal polygon vertices
    start_vertices: np.ndarray  # (k, 2) all start polygons' vertices, concatenated
    start_offsets: np.ndarray  # (p + 1,) polygon j = start_vertices[off[j]:off[j + 1]]
    start_cdf: np.ndarray  # (p,) cumulative area share of the start polygons
    bounds: np.ndarray  # (4,) xmin, ymin, xmax, ymax
    test_starts: np.ndarray  # (t, 3) fixed test start poses (x, y, theta)


def _polygon_area(vertices: np.ndarray) -> float:
    x, y = vertices[:, 0], vertices[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)


def world_arrays(world: World) -> WorldArrays:
    """Convert a validated :class:`~sim.world.World` into kernel arrays."""
    walls = np.array([[*w.start, *w.end] for w in world.walls], dtype=np.float64).reshape(-1, 4)
    if world.landmarks:
        landmarks = np.array([w.landmark for w in world.walls], dtype=np.int64)
    else:
        landmarks = np.full(len(world.walls), -1, dtype=np.int64)
    polygons = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in world.start_regions]
    offsets = np.zeros(len(polygons) + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(p) for p in polygons])
    areas = np.array([_polygon_area(p) for p in polygons], dtype=np.float64)
    cdf = np.cumsum(areas) / areas.sum()
    cdf[-1] = 1.0
    b = world.bounds
    tests = np.array([[p.x, p.y, p.theta] for p in world.test_starts], dtype=np.float64)
    return WorldArrays(
        walls=np.ascontiguousarray(walls),
        landmarks=landmarks,
        goal=np.asarray(world.goal, dtype=np.float64).reshape(-1, 2),
        start_vertices=np.concatenate(polygons).astype(np.float64),
        start_offsets=offsets,
        start_cdf=cdf,
        bounds=np.array([b.xmin, b.ymin, b.xmax, b.ymax], dtype=np.float64),
        test_starts=tests.reshape(-1, 3),
    )
