"""The what-if tau' by wall identity (not the paper's; ``rlpr.regions.TauPrime``, issue 30):
its kernel against the shapely twin, equal to Eq. (1) with perfect lines, a superset of it
with holes that leaves the near bits alone, and an evaluation option that changes nothing else.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rlpr.episodes import detected_line_ids
from rlpr.evaluation import EvalConfig, LoadedPolicy, evaluate
from rlpr.kernels import ring_regions, rlpr_code, rlpr_code_by_wall
from rlpr.reference import reference_rlpr_code_by_wall
from rlpr.regions import (
    VARIANTS,
    RegionConfig,
    Variant,
    num_tau_prime_bits,
    regions,
    ring_names,
)
from rlpr.transfer import TransferredPolicy
from sim.config import SimConfig
from sim.loading import load_world
from sim.simulator import Simulator

R, D = 0.25, 0.5
CONFIG = RegionConfig(box_half_size=R, near_depth=D)
NEAR_DEPTH = 0.7  # the default reading's


# A 1 mm grid shifted off every region boundary (as in test_bits.py): no degenerate input.
OFFSET = np.array([0.000314159, 0.000271828, 0.000314159, 0.000271828])


@st.composite
def walls_of_pieces(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """Segments, short and long, near the box and far, and for each the id of the wall it is a
    piece of (few walls, many pieces)."""
    n = draw(st.integers(0, 12))
    rows = []
    for _ in range(n):
        lim = draw(st.sampled_from([1200, 4500]))
        i, j = draw(st.integers(-lim, lim)), draw(st.integers(-lim, lim))
        span = draw(st.sampled_from([30, 600, 4500]))
        di, dj = draw(st.integers(-span, span)), draw(st.integers(-span, span)) or 1
        rows.append((i, j, i + di, j + dj))
    lines = np.asarray(rows, dtype=np.float64).reshape(-1, 4) * 1e-3 + OFFSET
    ids = draw(st.lists(st.integers(0, 3), min_size=n, max_size=n))
    return lines, np.asarray(ids, dtype=np.int64)


@pytest.mark.parametrize("variant", VARIANTS)
@settings(max_examples=400, derandomize=True, deadline=None)
@given(pieces=walls_of_pieces())
def test_kernel_equals_the_shapely_twin(variant: Variant,
                                        pieces: tuple[np.ndarray, np.ndarray]) -> None:
    lines, ids = pieces
    code = rlpr_code_by_wall(lines, ids, len(lines), variant == "split", R, D)
    assert code == reference_rlpr_code_by_wall(lines, ids, variant, CONFIG)
    # every bit of Eq. (1) is set too, and one wall per piece is Eq. (1) itself
    paper = rlpr_code(lines, len(lines), variant == "split", R, D)
    assert paper & ~code == 0
    alone = np.arange(len(lines), dtype=np.int64)
    assert rlpr_code_by_wall(lines, alone, len(lines), variant == "split", R, D) == paper


@pytest.mark.parametrize("variant", VARIANTS)
def test_ring_regions_are_the_polygons(variant: Variant) -> None:
    """Random segments: the ring mask names exactly the ring polygons each meets (cut far out,
    so that they hold every segment)."""
    from shapely.geometry import LineString, Polygon

    config = RegionConfig(box_half_size=R, near_depth=D, outer_extent=50.0)
    polys = {reg.name: Polygon(reg.vertices) for reg in regions(variant, config)
             if reg.kind == "ring"}
    rng = np.random.default_rng(30)
    for x0, y0, x1, y1 in rng.uniform(-4.0, 4.0, size=(500, 4)):
        mask = int(ring_regions(x0, y0, x1, y1, variant == "split", R))
        segment = LineString([(x0, y0), (x1, y1)])
        expected = sum(1 << j for j, name in enumerate(ring_names(variant))
                       if segment.intersects(polys[name]))
        assert mask == expected


def _observations(world: str, rho: int | None, poses: int,
                  seed: int = 1) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """(lines, line ids) of ``poses`` random resets of a Simulator in ``world``."""
    simulator = Simulator(load_world(world), SimConfig(rho=rho), seed=seed)
    for _ in range(poses):
        simulator.reset()
        n = simulator.num_lines
        yield (simulator.buffers.lines[:n].copy(),
               detected_line_ids(simulator.buffers, simulator.params, n).copy())


@pytest.mark.parametrize("world", ["office", "loop"])
def test_on_perfect_lines_by_wall_is_eq1(world: str) -> None:
    """Perfect lines give one piece per visible wall: the what-if is the paper's psi_r."""
    seen = set()
    for lines, ids in _observations(world, None, 600):
        for split in (False, True):
            code = rlpr_code_by_wall(lines, ids, len(lines), split, R, NEAR_DEPTH)
            assert code == rlpr_code(lines, len(lines), split, R, NEAR_DEPTH)
            seen.add(int(code))
    assert len(seen) > 50  # many situations, not one code again and again


@pytest.mark.parametrize("world", ["office", "loop"])
@pytest.mark.parametrize("rho", [10, 20])
def test_with_holes_by_wall_only_adds_tau_prime_bits(world: str, rho: int) -> None:
    """Holes split walls into pieces: by wall, tau' is a superset of Eq. (1)'s, the near bits
    tau(R9..R13) are Eq. (1)'s, and some bits Eq. (1) loses to a hole come back."""
    added = 0
    for lines, ids in _observations(world, rho, 400):
        for variant in VARIANTS:
            split = variant == "split"
            paper = int(rlpr_code(lines, len(lines), split, R, NEAR_DEPTH))
            wall = int(rlpr_code_by_wall(lines, ids, len(lines), split, R, NEAR_DEPTH))
            tau_prime = (1 << num_tau_prime_bits(variant)) - 1
            assert paper & ~wall == 0
            assert paper & ~tau_prime == wall & ~tau_prime
            added += paper != wall
    assert added > 100


def test_line_ids_name_the_line_each_piece_lies_on() -> None:
    """Without endpoint jitter every detected piece lies on the line of collinear walls its id
    names (sim/lines.py): the ids are the noise model's units."""
    simulator = Simulator(load_world("office"), SimConfig(rho=10, endpoint_jitter=0.0), seed=3)
    geometry = simulator.buffers.lines_geometry
    for _ in range(100):
        simulator.reset()
        n = simulator.num_lines
        ids = detected_line_ids(simulator.buffers, simulator.params, n)
        for (x0, y0, x1, y1), line in zip(simulator.buffers.lines_world[:n], ids, strict=True):
            a, b = geometry[line, :2], geometry[line, 2:]
            direction = (b - a) / np.linalg.norm(b - a)
            for point in ((x0, y0), (x1, y1)):
                offset = np.asarray(point) - a
                assert abs(direction[0] * offset[1] - direction[1] * offset[0]) < 1e-9


def _psi_r_policy(variant: Variant = "eq1") -> LoadedPolicy:
    """A policy over psi_r alone with seeded random Q'(o', a): its action follows every bit."""
    codes = 1 << (11 if variant == "eq1" else 13)
    q = np.random.default_rng(5).normal(size=(codes, 3))
    transferred = TransferredPolicy(q, np.ones(codes, np.int64), np.ones((codes, 3), bool))
    return LoadedPolicy.from_transferred(transferred, variant)


def test_evaluation_by_wall_changes_only_what_the_policy_sees() -> None:
    world, policy = load_world("loop"), _psi_r_policy()
    config = EvalConfig(mode="wander", runs=6, steps=300, seed=2)
    perfect = [evaluate(policy, world, SimConfig(), config, tau_prime=m).record
               for m in ("piece", "wall")]
    for a, b in zip(perfect[0], perfect[1], strict=True):
        np.testing.assert_array_equal(a, b)
    noisy = [evaluate(policy, world, SimConfig(rho=10), config, tau_prime=m).record
             for m in ("piece", "wall")]
    np.testing.assert_array_equal(noisy[0].poses[:, 0], noisy[1].poses[:, 0])  # same starts
    assert not np.array_equal(noisy[0].poses, noisy[1].poses)
    with pytest.raises(ValueError, match="tau_prime: expected one of"):
        evaluate(policy, world, SimConfig(), config, tau_prime="line")  # type: ignore[arg-type]
