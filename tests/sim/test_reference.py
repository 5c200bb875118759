"""The numba sensing kernels against the shapely reference, on thousands of random poses.

Every check compares one kernel observation with the reference computed independently from
the same pose: the landmark scan (same wall, same id, same distance), the visible intervals,
the pieces after the rho holes (the holes the kernel drew), and the detected lines (from the
jitter uniforms the kernel drew), all within 1e-9.
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim.arrays import WorldArrays, world_arrays
from sim.config import RUNNING, SimConfig
from sim.kernels.loop import random_policy_steps
from sim.kernels.robot import collides
from sim.kernels.sensing import (
    SensorBuffers,
    advance,
    draw_episode_holes,
    make_buffers,
    observe,
)
from sim.lines import collinear_chains
from sim.loading import list_worlds, load_world
from sim.reference import (
    ReferenceSimulator,
    reference_collides,
    reference_landmarks,
    reference_line_intervals,
    reference_lines,
    reference_pieces,
    reference_random_policy_steps,
    reference_visible,
)
from tests.support.strategies import arrays_from_walls, office_worlds, random_poses, segment_worlds

TOLERANCE = 1e-9
POSES_PER_WORLD = 10


def property_settings(max_examples: int) -> settings:
    return settings(max_examples=max_examples, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])

configs = st.builds(
    lambda rho, prolongation, sigma, line_range, merge, count, placement: SimConfig(
        rho=rho, prolongation=prolongation, sigma=sigma, line_range=line_range,
        landmark_range=line_range + 0.5, max_lines=8192, merge_collinear=merge,
        hole_count=count, hole_placement=placement,
    ),
    rho=st.sampled_from([None, 1, 10, 20]),
    prolongation=st.sampled_from([0.0, 0.05]),
    sigma=st.sampled_from([1.0, 0.6]),
    line_range=st.sampled_from([2.5, 4.0, 6.0]),
    merge=st.booleans(),
    count=st.sampled_from(["proportional", "per-line"]),
    placement=st.sampled_from(["independent", "separate"]),
)


def kernel_intervals(wall: np.ndarray, t0: np.ndarray, t1: np.ndarray, n: int) -> list:
    return [(int(wall[k]), float(t0[k]), float(t1[k])) for k in range(n)]


def assert_same_intervals(kernel: list, reference: list, what: str) -> None:
    assert [w for w, _, _ in kernel] == [w for w, _, _ in reference], what
    found = np.array([(t0, t1) for _, t0, t1 in kernel]).reshape(-1, 2)
    expected = np.array([(t0, t1) for _, t0, t1 in reference]).reshape(-1, 2)
    np.testing.assert_allclose(found, expected, rtol=0, atol=TOLERANCE, err_msg=what)


def check_observation(arrays: WorldArrays, config: SimConfig, pose: np.ndarray,
                      rng: np.random.Generator, buf: SensorBuffers) -> None:
    params = config.kernel_params()
    num_lines = observe(pose, arrays.walls, arrays.landmarks, params, rng, buf)
    where = f"pose {pose.tolist()}"

    ids, hits, distances = reference_landmarks(arrays.walls, arrays.landmarks, pose,
                                               params.ray_angles, config.landmark_range,
                                               buf.ray_dropped)
    assert buf.ray_wall.tolist() == hits.tolist(), where
    assert buf.landmarks.tolist() == ids.tolist(), where
    np.testing.assert_allclose(buf.ray_distance, distances, rtol=0, atol=TOLERANCE)

    visible = reference_visible(arrays.walls, pose, config.line_range)
    counts = buf.counts
    assert_same_intervals(kernel_intervals(buf.vis_wall, buf.vis_t0, buf.vis_t1, counts[1]),
                          visible, f"visible at {where}")
    units, seen = arrays.walls, visible
    if config.merge_collinear:
        chains = collinear_chains(arrays.walls)
        units = chains.lines
        seen = reference_line_intervals(arrays.walls, chains.lines, chains.line_of_wall, visible)
    if config.rho is None:
        pieces, jitter_size = seen, 0.0
    else:
        pieces = reference_pieces(units, seen, buf.holes, buf.hole_count)
        assert_same_intervals(
            kernel_intervals(buf.piece_wall, buf.piece_t0, buf.piece_t1, counts[2]),
            pieces, f"pieces at {where}",
        )
        jitter_size = config.endpoint_jitter
    world, robot = reference_lines(units, pieces, pose, buf.jitter, jitter_size,
                                   config.prolongation)
    assert num_lines == len(pieces)
    np.testing.assert_allclose(buf.lines_world[:num_lines], world, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(buf.lines[:num_lines], robot, rtol=0, atol=TOLERANCE)


def check_world(arrays: WorldArrays, config: SimConfig, seed: int) -> None:
    rng = np.random.default_rng(seed)
    buf = make_buffers(arrays, config.kernel_params())
    for pose in random_poses(arrays, rng, POSES_PER_WORLD):
        check_observation(arrays, config, pose, rng, buf)


@pytest.mark.slow(seconds=18)
@property_settings(600)
@given(arrays=segment_worlds(), config=configs, seed=st.integers(0, 2**32 - 1))
def test_kernel_matches_reference_on_random_segment_worlds(
    arrays: WorldArrays, config: SimConfig, seed: int
) -> None:
    check_world(arrays, config, seed)


@pytest.mark.slow(seconds=9)
@property_settings(300)
@given(arrays=office_worlds(), config=configs, seed=st.integers(0, 2**32 - 1))
def test_kernel_matches_reference_on_office_like_worlds(
    arrays: WorldArrays, config: SimConfig, seed: int
) -> None:
    check_world(arrays, config, seed)


@property_settings(100)
@given(arrays=segment_worlds(), seed=st.integers(0, 2**32 - 1))
def test_collision_matches_reference(arrays: WorldArrays, seed: int) -> None:
    """Swept discs from clear poses, short and long moves: many collide, many do not."""
    rng = np.random.default_rng(seed)
    outcomes = []
    for pose in random_poses(arrays, rng, 20):
        length = rng.choice([0.0, 0.15, 1.0, 3.0]) * rng.uniform(0.5, 1.0)
        x1 = pose[0] + length * np.cos(pose[2])
        y1 = pose[1] + length * np.sin(pose[2])
        radius = rng.uniform(0.1, 0.25)
        expected = reference_collides(pose[0], pose[1], x1, y1, radius, arrays.walls)
        assert collides(pose[0], pose[1], x1, y1, radius, arrays.walls) == expected
        outcomes.append(expected)
    assert len(outcomes) == 20


def test_collision_sample_has_both_outcomes() -> None:
    """The collision property above is not vacuous on a box world."""
    arrays = arrays_from_walls(np.array([[0, 0, 4, 0], [4, 0, 4, 4], [4, 4, 0, 4], [0, 4, 0, 0.0]]),
                               (0.0, 0.0, 4.0, 4.0))
    rng = np.random.default_rng(3)
    results = set()
    for pose in random_poses(arrays, rng, 50):
        x1, y1 = pose[0] + 2.0 * np.cos(pose[2]), pose[1] + 2.0 * np.sin(pose[2])
        results.add(bool(collides(pose[0], pose[1], x1, y1, 0.25, arrays.walls)))
        assert results >= {reference_collides(pose[0], pose[1], x1, y1, 0.25, arrays.walls)}
    assert results == {True, False}


# --- the whole simulator ---------------------------------------------------------------------
def office_arrays() -> WorldArrays:
    walls = np.array([[0, 0, 8, 0], [8, 0, 8, 6], [8, 6, 6, 6], [6, 6, 6, 2], [6, 2, 0, 2],
                      [0, 2, 0, 0], [3.1, 0.0, 3.1, 0.4]], dtype=np.float64)
    arrays = arrays_from_walls(walls, (0.0, 0.0, 8.0, 6.0), [(0, 0), (6, 0), (6, 2), (0, 2)])
    return arrays._replace(goal=np.array([[6.0, 5.0], [8.0, 5.0], [8.0, 6.0], [6.0, 6.0]]))


NOISY_CONFIGS = [
    SimConfig(),
    SimConfig(rho=20, prolongation=0.05, sigma=0.6),
    SimConfig(rho=10, noise_redraw="episode", step_limit=30),
    SimConfig(rho=10, merge_collinear=True, hole_count="per-line", hole_placement="separate"),
    SimConfig(rho=20, merge_collinear=True, noise_redraw="episode", step_limit=30),
]
NOISY_IDS = ["perfect", "rho20-sigma", "episode", "merged-per-line-separate", "merged-episode"]


@pytest.mark.parametrize("config", NOISY_CONFIGS, ids=NOISY_IDS)
def test_reference_loop_reproduces_the_compiled_loop(config: SimConfig) -> None:
    """Same seed: the shapely loop takes exactly the compiled loop's random draws."""
    arrays = office_arrays()
    params = config.kernel_params()
    compiled = random_policy_steps(
        arrays.walls, arrays.landmarks, arrays.goal, arrays.start_vertices, arrays.start_offsets,
        arrays.start_cdf, params, np.random.default_rng(11), make_buffers(arrays, params), 400,
    )
    reference = reference_random_policy_steps(arrays, config, np.random.default_rng(11), 400)
    assert reference == compiled
    assert compiled[0] > 1 and compiled[1] > 400  # several episodes, lines seen


@pytest.mark.parametrize("config", NOISY_CONFIGS[1:], ids=NOISY_IDS[1:])
def test_reference_simulator_follows_the_kernel_step_by_step(config: SimConfig) -> None:
    arrays, params = office_arrays(), config.kernel_params()
    start = np.array([1.0, 1.0, 0.3])
    reference = ReferenceSimulator(arrays, config, np.random.default_rng(5))
    expected = reference.reset(start)
    pose, kernel_rng, buf = start.copy(), np.random.default_rng(5), make_buffers(arrays, params)
    draw_episode_holes(arrays.walls, params, kernel_rng, buf)
    for step, action in enumerate(np.random.default_rng(0).integers(0, 3, 60)):
        n = observe(pose, arrays.walls, arrays.landmarks, params, kernel_rng, buf)
        assert buf.landmarks.tolist() == expected.landmarks.tolist()
        np.testing.assert_allclose(buf.lines[:n], expected.lines, rtol=0, atol=TOLERANCE)
        _, status = advance(pose, int(action), step, arrays.walls, arrays.goal, params, kernel_rng)
        assert reference.step(int(action))[1] == status
        assert np.array_equal(pose, reference.pose)
        if status != RUNNING:
            break
        expected = reference.observe()
    assert step > 5


@pytest.mark.parametrize("world_name", list_worlds())
@pytest.mark.parametrize("config", [SimConfig(max_lines=8192), NOISY_CONFIGS[1],
                                    NOISY_CONFIGS[3]], ids=["perfect", "rho20", "rho10-merged"])
def test_kernel_matches_reference_on_the_shipped_worlds(world_name: str, config: SimConfig) -> None:
    arrays = world_arrays(load_world(world_name))
    rng = np.random.default_rng(zlib.crc32(world_name.encode()))
    buf = make_buffers(arrays, config.kernel_params())
    for pose in random_poses(arrays, rng, 150):
        check_observation(arrays, config, pose, rng, buf)
