"""The slow, obviously-right twin of ``rlpr/kernels.py``: psi_r with shapely.

Builds shapely polygons from the region data of ``rlpr/regions.py`` and applies the paper's
definitions literally, one segment at a time:

* tau(i): some segment intersects region i;
* tau'(i): some single segment intersects both R(i+1) and R(i).

It shares no geometry code with the kernel (which tests boundary rays and clips against
boxes). The unbounded regions R1..R8 are cut far enough out that every segment fits inside.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from shapely.geometry import LineString, Polygon

from rlpr.regions import NEAR, RegionConfig, Variant, regions, tau_prime_pairs


def _region_polygons(variant: Variant, config: RegionConfig) -> dict[str, Polygon]:
    return {reg.name: Polygon(reg.vertices) for reg in regions(variant, config)}


def _as_segments(lines: np.ndarray | Iterable[Sequence[float]]) -> list[tuple[float, ...]]:
    return [tuple(float(v) for v in row) for row in lines]


def reference_rlpr_code(
    lines: np.ndarray | Iterable[Sequence[float]],
    variant: Variant = "eq1",
    config: RegionConfig | None = None,
) -> int:
    """psi_r of the segments ``lines`` (rows ``(x0, y0, x1, y1)``, robot frame, all valid)."""
    config = config or RegionConfig()
    segments = _as_segments(lines)
    reach = max((abs(v) for seg in segments for v in seg), default=0.0)
    if reach >= config.outer_extent:  # the kernel's R1..R8 are unbounded
        config = config.model_copy(update={"outer_extent": 2.0 * reach + 1.0})
    polys = _region_polygons(variant, config)
    pairs = tau_prime_pairs(variant)
    code = 0
    for x0, y0, x1, y1 in segments:
        seg = LineString([(x0, y0), (x1, y1)])
        touched = {name for name, poly in polys.items() if seg.intersects(poly)}
        for k, (outer, inner) in enumerate(pairs):
            if outer in touched and inner in touched:
                code |= 1 << k
        for j, name in enumerate(NEAR):
            if name in touched:
                code |= 1 << (len(pairs) + j)
    return code
