"""psi_r from the numba kernel against the shapely reference, and situations with known bits."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rlpr.kernels import rlpr_code, segment_codes
from rlpr.reference import reference_rlpr_code
from rlpr.regions import VARIANTS, RegionConfig, Variant, bit_labels, mirror_permutation

R = 0.25
D = 0.5
CONFIG = RegionConfig(box_half_size=R, near_depth=D)

# Coordinates on a 1 mm grid shifted by offsets that differ per axis, so no endpoint lies on a
# region boundary (x, y = +-0.25, +-0.75 and the diagonals y = +-x): no exact-degenerate input.
X_OFFSET = 0.000314159
Y_OFFSET = 0.000271828
# Near misses: one endpoint of some segments sits 1e-6..1e-2 off a boundary line or corner
# (the other stays on the grid above, so no segment runs exactly through a corner).
BOUNDARY_X = (-R - D, -R, R, R + D)
BOUNDARY_Y = (-R, R, R + D)
MISS = st.sampled_from([1e-6, -1e-6, 1e-4, -1e-4, 1e-2, -1e-2])


@st.composite
def _near_miss_point(draw: st.DrawFn) -> tuple[float, float]:
    kind = draw(st.sampled_from(["corner", "vertical", "horizontal", "diagonal"]))
    gx = draw(st.integers(-1500, 1500)) * 1e-3 + X_OFFSET
    gy = draw(st.integers(-1500, 1500)) * 1e-3 + Y_OFFSET
    bx = draw(st.sampled_from(BOUNDARY_X)) + draw(MISS)
    by = draw(st.sampled_from(BOUNDARY_Y)) + 1.37 * draw(MISS)
    if kind == "corner":
        return bx, by
    if kind == "vertical":
        return bx, gy
    if kind == "horizontal":
        return gx, by
    return gx, draw(st.sampled_from([1.0, -1.0])) * gx + 1.37 * draw(MISS)


@st.composite
def segment_sets(draw: st.DrawFn) -> np.ndarray:
    n = draw(st.integers(0, 12))
    rows = []
    for _ in range(n):
        near = draw(st.booleans())  # half of the segments start close to the box
        lim = 1200 if near else 4500
        i, j = draw(st.integers(-lim, lim)), draw(st.integers(-lim, lim))
        span = draw(st.sampled_from([30, 600, 4500]))
        di, dj = draw(st.integers(-span, span)), draw(st.integers(-span, span))
        if di == 0 and dj == 0:
            dj = 1  # no zero-length segments
        x1, y1 = (i + di) * 1e-3 + X_OFFSET, (j + dj) * 1e-3 + Y_OFFSET
        if draw(st.integers(0, 3)) == 0:
            x0, y0 = draw(_near_miss_point())
        else:
            x0, y0 = i * 1e-3 + X_OFFSET, j * 1e-3 + Y_OFFSET
        rows.append((x0, y0, x1, y1))
    return np.asarray(rows, dtype=np.float64).reshape(-1, 4)


def _kernel(lines: np.ndarray, variant: Variant) -> int:
    buf = np.full((max(len(lines), 1) + 3, 4), np.nan)  # rows past n must be ignored
    buf[: len(lines)] = lines
    return int(rlpr_code(buf, len(lines), variant == "split", R, D))


def _bits(variant: Variant, *labels: str) -> int:
    names = bit_labels(variant)
    return sum(1 << names.index(label) for label in labels)


@pytest.mark.slow(seconds=10)
@pytest.mark.parametrize("variant", VARIANTS)
@settings(max_examples=2000, derandomize=True, deadline=None)
@given(lines=segment_sets())
def test_kernel_equals_shapely_reference(variant: Variant, lines: np.ndarray) -> None:
    assert _kernel(lines, variant) == reference_rlpr_code(lines, variant, CONFIG)


@pytest.mark.parametrize("variant", VARIANTS)
def test_kernel_equals_reference_on_uniform_random_segments(variant: Variant) -> None:
    rng = np.random.default_rng(20240603)
    for _ in range(300):
        n = int(rng.integers(1, 20))
        start = rng.uniform(-1.5, 1.5, size=(n, 2))
        lines = np.hstack([start, start + rng.normal(0, 1.0, size=(n, 2))])
        assert _kernel(lines, variant) == reference_rlpr_code(lines, variant, CONFIG)


@pytest.mark.parametrize("variant", VARIANTS)
@settings(max_examples=300, derandomize=True, deadline=None)
@given(lines=segment_sets())
def test_mirroring_left_right_permutes_the_bits(variant: Variant, lines: np.ndarray) -> None:
    mirrored = lines * np.array([-1.0, 1.0, -1.0, 1.0])
    code = _kernel(lines, variant)
    perm = mirror_permutation(variant)
    expected = sum(1 << perm[k] for k in range(len(perm)) if code >> k & 1)
    assert _kernel(mirrored, variant) == expected


@pytest.mark.parametrize("variant", VARIANTS)
@settings(max_examples=200, derandomize=True, deadline=None)
@given(lines=segment_sets())
def test_code_is_the_or_of_the_segment_codes(variant: Variant, lines: np.ndarray) -> None:
    per_segment = segment_codes(lines, len(lines), variant == "split", R, D)
    assert per_segment.shape == (len(lines),)
    assert int(np.bitwise_or.reduce(per_segment, initial=0)) == _kernel(lines, variant)


@pytest.mark.parametrize("variant", VARIANTS)
def test_no_segments_no_bits(variant: Variant) -> None:
    assert _kernel(np.zeros((0, 4)), variant) == 0
    assert rlpr_code(np.ones((5, 4)), 0, variant == "split", R, D) == 0
    assert reference_rlpr_code(np.zeros((0, 4)), variant, CONFIG) == 0


CORRIDOR = np.array([[1.0, -3.8, 1.0, 3.8], [-1.0, -3.8, -1.0, 3.8]])
"""Centred in a 2 m corridor: walls at x = +-1 along the heading, 3.8 m back and ahead."""


def test_centred_in_a_2m_corridor_eq1() -> None:
    # Each wall runs through a back, a side and a front region (R1, R2, R3 on the right), so it
    # spans both boundaries of its side region; 0.75 m of clearance to each wall: nothing near.
    assert _kernel(CORRIDOR, "eq1") == _bits("eq1", "tau'(R1)", "tau'(R2)", "tau'(R5)", "tau'(R6)")
    # Only the walls ahead of the box's back edge: R2 -> R3 but no longer R1 -> R2.
    ahead = CORRIDOR.copy()
    ahead[:, 1] = -0.2
    assert _kernel(ahead, "eq1") == _bits("eq1", "tau'(R2)", "tau'(R5)")


def test_centred_in_a_2m_corridor_split() -> None:
    # The right wall also crosses the diagonal y = x at y = 1 (R3a -> R3b), the left wall y = -x.
    assert _kernel(CORRIDOR, "split") == _bits(
        "split", "tau'(R1)", "tau'(R2)", "tau'(R3a)", "tau'(R5b)", "tau'(R5a)", "tau'(R6)"
    )
    # Seen only up to 0.9 m ahead, they stay in R3a / R5a.
    short = CORRIDOR.copy()
    short[:, 3] = 0.9
    assert _kernel(short, "split") == _bits(
        "split", "tau'(R1)", "tau'(R2)", "tau'(R5a)", "tau'(R6)"
    )


def test_wall_across_the_front_at_0_4m() -> None:
    wall = np.array([[-2.0, 0.4, 2.0, 0.4]])
    # Eq. (1): it lies in R5, R4, R3 and in the near regions R12, R11, R10.
    assert _kernel(wall, "eq1") == _bits(
        "eq1", "tau'(R3)", "tau'(R4)", "tau(R10)", "tau(R11)", "tau(R12)"
    )
    # Split: R5a, R5b, R4, R3b, R3a (it crosses both diagonals, at x = +-0.4).
    assert _kernel(wall, "split") == _bits(
        "split", "tau'(R3a)", "tau'(R3b)", "tau'(R4)", "tau'(R5b)",
        "tau(R10)", "tau(R11)", "tau(R12)",
    )  # fmt: skip
    # A short wall only in front of the box: R11 alone, no spanning.
    assert _kernel(np.array([[-0.2, 0.4, 0.2, 0.4]]), "eq1") == _bits("eq1", "tau(R11)")


def test_touching_counts_regions_are_closed() -> None:
    # A segment ending exactly on the R3|R4 boundary x = r sets tau'(R3): both closed sets meet.
    seg = np.array([[0.25, 1.0, 1.0, 1.0]])
    assert _kernel(seg, "eq1") == _bits("eq1", "tau'(R3)")
    assert reference_rlpr_code(seg, "eq1", CONFIG) == _bits("eq1", "tau'(R3)")
    # One reaching x = r + d exactly touches R9.
    seg = np.array([[0.75, 0.0, 2.0, 0.0]])
    assert _kernel(seg, "eq1") == _bits("eq1", "tau(R9)")
    assert reference_rlpr_code(seg, "eq1", CONFIG) == _bits("eq1", "tau(R9)")


def test_far_walls_beyond_the_outer_extent_still_count() -> None:
    # R1..R8 are unbounded in the kernel; the reference widens its polygons to match.
    seg = np.array([[9.0, -20.0, 9.0, 20.0]])
    assert _kernel(seg, "eq1") == _bits("eq1", "tau'(R1)", "tau'(R2)")
    assert reference_rlpr_code(seg, "eq1", CONFIG) == _kernel(seg, "eq1")
