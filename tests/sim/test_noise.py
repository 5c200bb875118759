"""The line noise model of Section 4.1 in numbers, and the lines of collinear walls.

The paper states one number of its noise model: a 5 m wall is detected as (rho + 1) / 2 + 1
pieces on average. Each reading of the hole model is checked against it, and the lines that
collinear walls form are checked against shapely's own line merge.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.arrays import world_arrays
from sim.config import SimConfig
from sim.kernels.noise import draw_holes, max_holes_per_wall
from sim.kernels.sensing import make_buffers, observe
from sim.lines import collinear_chains
from sim.loading import list_worlds, load_world
from tests.support.strategies import arrays_from_walls


def pieces_of_one_wall(config: SimConfig, length: float, draws: int, seed: int = 0) -> np.ndarray:
    """Pieces a lone wall of ``length`` is cut into by ``draws`` independent hole draws."""
    walls = np.array([[0.0, 0.0, length, 0.0]])
    params = config.kernel_params()
    capacity = max_holes_per_wall(walls, params.rho, params.hole_unit_length)
    holes, count = np.zeros((1, capacity, 2)), np.zeros(1, np.int64)
    rng = np.random.default_rng(seed)
    out = np.zeros(draws, np.int64)
    indices = np.zeros(1, np.int64)
    for i in range(draws):
        draw_holes(rng, walls, indices, 1, params, holes, count)
        covered = holes[0, : count[0]].clip(0.0, 1.0)
        free = shapely.LineString([(0, 0), (1, 0)])
        for a, b in covered:
            if b > a:
                free = free.difference(shapely.box(a, -1, b, 1))
        out[i] = len([g for g in shapely.get_parts(free) if g.length > 1e-12])
    return out


@pytest.mark.parametrize("placement", ["independent", "separate"])
@pytest.mark.parametrize("rho", [1, 10, 20])
def test_a_5_m_wall_gives_the_papers_mean_number_of_pieces(placement: str, rho: int) -> None:
    pieces = pieces_of_one_wall(SimConfig(rho=rho, hole_placement=placement), 5.0, 4000)
    stated = (rho + 1) / 2 + 1
    if placement == "separate" or rho == 1:  # every hole inside, apart: exactly k + 1 pieces
        assert abs(pieces.mean() - stated) < 0.05 * stated
    else:  # overlapping holes, and holes past an end, lose pieces: 5.1 at rho 10, 6.9 at 20
        assert 0.5 * stated < pieces.mean() < 0.85 * stated


def test_separate_holes_never_overlap_and_stay_inside() -> None:
    walls = np.array([[0.0, 0.0, 1.3, 0.0]])
    params = SimConfig(rho=20, hole_placement="separate").kernel_params()
    capacity = max_holes_per_wall(walls, params.rho, params.hole_unit_length)
    holes, count = np.zeros((1, capacity, 2)), np.zeros(1, np.int64)
    rng = np.random.default_rng(1)
    seen_counts = set()
    for _ in range(500):
        draw_holes(rng, walls, np.zeros(1, np.int64), 1, params, holes, count)
        h = holes[0, : count[0]]
        seen_counts.add(int(count[0]))
        assert count[0] <= 1.3 / 0.2 - 1  # room between the holes
        assert np.all(h[:, 0] >= 0) and np.all(h[:, 1] <= 1 + 1e-12)
        assert np.all(h[1:, 0] >= h[:-1, 1] - 1e-12)
        np.testing.assert_allclose(h[:, 1] - h[:, 0], 0.2 / 1.3)
    assert len(seen_counts) > 3


def test_per_line_count_ignores_the_length() -> None:
    short = pieces_of_one_wall(SimConfig(rho=10, hole_count="per-line",
                                         hole_placement="separate"), 3.0, 2000)
    long = pieces_of_one_wall(SimConfig(rho=10, hole_count="per-line",
                                        hole_placement="separate"), 12.0, 2000)
    assert abs(short.mean() - long.mean()) < 0.3
    proportional = pieces_of_one_wall(SimConfig(rho=10, hole_placement="separate"), 12.0, 2000)
    assert proportional.mean() > 2 * long.mean()


def test_the_first_guess_hole_stream_is_unchanged() -> None:
    """Proportional independent holes draw (k, rounding, centres) as they always did."""
    walls = np.array([[0.0, 0.0, 5.0, 0.0]])
    params = SimConfig(rho=10, hole_placement="independent",
                       hole_count="proportional").kernel_params()
    holes, count = np.zeros((1, 30, 2)), np.zeros(1, np.int64)
    rng = np.random.default_rng(7)
    draw_holes(rng, walls, np.zeros(1, np.int64), 1, params, holes, count)
    check = np.random.default_rng(7)
    k = check.integers(0, 12)
    n = int(np.floor(k * 5.0 / 5.0 + check.random()))
    centres = np.sort([check.random() for _ in range(n)])
    assert count[0] == n
    np.testing.assert_allclose(holes[0, :n, 0], centres - 0.02)


# --- lines of collinear walls -------------------------------------------------------------------


@pytest.mark.parametrize("name", list_worlds())
def test_chains_are_shapelys_line_merge(name: str) -> None:
    walls = world_arrays(load_world(name)).walls
    chains = collinear_chains(walls)
    for line in range(chains.lines.shape[0]):
        members = walls[chains.line_of_wall == line]
        pieces = shapely.linestrings(members.reshape(-1, 2, 2))
        merged = shapely.line_merge(shapely.union_all(pieces))
        assert merged.geom_type == "LineString"
        assert merged.length == pytest.approx(np.hypot(*(chains.lines[line, 2:]
                                                         - chains.lines[line, :2])))
        assert len(shapely.remove_repeated_points(shapely.simplify(merged, 1e-9)).coords) == 2


def test_office_walls_cut_for_landmarks_are_fewer_lines() -> None:
    chains = collinear_chains(world_arrays(load_world("office")).walls)
    assert chains.lines.shape[0] < chains.line_of_wall.shape[0]


@settings(max_examples=60, deadline=None, derandomize=True)
@given(cuts=st.lists(st.floats(0.05, 0.95), min_size=1, max_size=4, unique=True),
       angle=st.floats(0, 3.1), flip=st.lists(st.booleans(), min_size=5, max_size=5))
def test_a_wall_cut_anywhere_is_one_line(cuts: list[float], angle: float, flip: list[bool]) -> None:
    """Pieces of one straight wall, in any order and direction, map back onto it."""
    ts = [0.0, *sorted(cuts), 1.0]
    d = np.array([np.cos(angle), np.sin(angle)]) * 6.0
    walls = []
    for i in range(len(ts) - 1):
        a, b = ts[i] * d + 1.0, ts[i + 1] * d + 1.0
        walls.append([*b, *a] if flip[i] else [*a, *b])
    walls.append([20.0, 20.0, 21.0, 23.0])  # another wall, alone
    chains = collinear_chains(np.array(walls))
    assert chains.lines.shape[0] == 2
    assert len(set(chains.line_of_wall[:-1].tolist())) == 1
    for w, (s0, s1) in enumerate(chains.span[:-1]):
        line = chains.lines[chains.line_of_wall[w]]
        for s, end in ((s0, walls[w][:2]), (s1, walls[w][2:])):
            np.testing.assert_allclose(line[:2] + s * (line[2:] - line[:2]), end, atol=1e-9)


def test_merged_detection_sees_a_cut_wall_as_one_piece() -> None:
    """Perfect lines: three collinear walls in front of the robot are three pieces, or one."""
    walls = np.array([[-3.0, 2.0, -1.0, 2.0], [-1.0, 2.0, 1.0, 2.0], [1.0, 2.0, 3.0, 2.0]])
    arrays = arrays_from_walls(walls, (-4.0, -4.0, 4.0, 4.0))
    pose = np.array([0.0, 0.0, np.pi / 2])
    found = {}
    for merge in (False, True):
        params = SimConfig(merge_collinear=merge, line_range=4.0).kernel_params()  # sees all
        buf = make_buffers(arrays, params)
        found[merge] = observe(pose, arrays.walls, arrays.landmarks, params,
                               np.random.default_rng(0), buf)
        if merge:
            np.testing.assert_allclose(sorted(buf.lines_world[0, [0, 2]]), [-3.0, 3.0])
    assert found == {False: 3, True: 1}
