"""All randomness comes from one seeded Generator: same seed and actions, same trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from sim.arrays import world_arrays
from sim.config import RUNNING, SimConfig
from sim.kernels.loop import random_policy_steps
from sim.kernels.sensing import make_buffers
from sim.loading import load_world
from sim.simulator import Simulator
from tests.support.strategies import small_office_world

CONFIGS = {
    "perfect": SimConfig(),
    "noisy": SimConfig(rho=20, prolongation=0.05, sigma=0.6),
    "episode-holes": SimConfig(rho=10, noise_redraw="episode", escape_actions=True),
}


def run(world_name: str, config: SimConfig, seed: int, actions: np.ndarray) -> list[tuple]:
    """Every pose, reward, status and observation of a sequence of episodes."""
    world = small_office_world() if world_name == "test-office" else load_world(world_name)
    sim = Simulator(world, config, seed=seed)
    sim.reset()
    record = []
    for action in actions:
        if sim.status != RUNNING:
            sim.reset()
        result = sim.step(int(action) % config.num_actions)
        obs = sim.observe()
        record.append((sim.pose.tobytes(), result.reward, result.status,
                       obs.landmarks.tobytes(), obs.lines_robot.tobytes()))
    return record


@pytest.mark.parametrize("world_name", ["test-office", "office"])
@pytest.mark.parametrize("config_name", list(CONFIGS))
def test_same_seed_same_trajectory_bit_for_bit(world_name: str, config_name: str) -> None:
    config = CONFIGS[config_name]
    actions = np.random.default_rng(99).integers(0, 5, 300)
    first = run(world_name, config, 7, actions)
    assert first == run(world_name, config, 7, actions)
    assert len({status for _, _, status, _, _ in first}) > 1  # episodes did end


@pytest.mark.parametrize("config_name", list(CONFIGS))
def test_different_seeds_differ(config_name: str) -> None:
    config = CONFIGS[config_name]
    actions = np.random.default_rng(99).integers(0, 5, 100)
    first, second = run("office", config, 7, actions), run("office", config, 8, actions)
    assert [pose for pose, *_ in first] != [pose for pose, *_ in second]


def test_fixed_start_and_actions_reproduce_the_motion_noise() -> None:
    world = load_world("office")
    poses = []
    for _ in range(2):
        sim = Simulator(world, SimConfig(), seed=3)
        sim.reset(world.test_starts[0])
        sim.step(0)
        poses.append(sim.pose.copy())
    assert np.array_equal(poses[0], poses[1])
    other = Simulator(world, SimConfig(), seed=4)
    other.reset(world.test_starts[0])
    other.step(0)
    assert not np.array_equal(poses[0], other.pose)


def compiled_run(config: SimConfig, seed: int) -> tuple[int, int]:
    arrays = world_arrays(load_world("office"))
    params = config.kernel_params()
    return random_policy_steps(
        arrays.walls, arrays.landmarks, arrays.goal, arrays.start_vertices, arrays.start_offsets,
        arrays.start_cdf, params, np.random.default_rng(seed), make_buffers(arrays, params), 5000,
    )


@pytest.mark.parametrize("config_name", list(CONFIGS))
def test_random_policy_steps_is_deterministic(config_name: str) -> None:
    config = CONFIGS[config_name]
    first = compiled_run(config, 1)
    assert first == compiled_run(config, 1)
    assert first != compiled_run(config, 2)
    assert first[0] > 1 and first[1] > 0
