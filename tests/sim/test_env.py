"""The Gymnasium env: API conformance, seeding, observations, episode ends, rendering."""

from __future__ import annotations

import warnings
from collections.abc import Iterator

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from rlpr.env import ENV_ID
from sim.config import SimConfig
from sim.env import RLPRNavEnv
from tests.support.strategies import small_office_world


@pytest.fixture
def env() -> Iterator[RLPRNavEnv]:
    environment = RLPRNavEnv("office", SimConfig(rho=10, sigma=0.8), render_mode="rgb_array")
    yield environment
    environment.close()


@pytest.mark.parametrize("config", [SimConfig(), SimConfig(rho=20, prolongation=0.05,
                                                           escape_actions=True)])
def test_passes_the_gymnasium_env_checker(config: SimConfig) -> None:
    environment = gymnasium.make(ENV_ID, config=config, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker warns about what it finds doubtful
        check_env(environment.unwrapped, skip_render_check=False)
    environment.close()


def test_registered_id_makes_the_office_env() -> None:
    environment = gymnasium.make(ENV_ID)
    assert isinstance(environment.unwrapped, RLPRNavEnv)
    assert environment.unwrapped.world.name == "office"
    obs, info = environment.reset(seed=1)
    assert environment.observation_space.contains(obs)
    assert info["status"] == "running"
    environment.close()


def rollout(environment: RLPRNavEnv, seed: int, steps: int = 200) -> list:
    obs, _ = environment.reset(seed=seed)
    record = [obs["lines"].tobytes()]
    actions = np.random.default_rng(0).integers(0, 3, steps)
    for action in actions:
        obs, reward, terminated, truncated, info = environment.step(action)
        record.append((obs["landmarks"].tobytes(), obs["lines"].tobytes(), reward, info["pose"]))
        if terminated or truncated:
            obs, _ = environment.reset()
            record.append(obs["lines"].tobytes())
    return record


def test_same_seed_same_episodes(env: RLPRNavEnv) -> None:
    first = rollout(env, 5)
    assert first == rollout(env, 5)
    assert first != rollout(env, 6)


def test_observation_matches_the_simulator(env: RLPRNavEnv) -> None:
    obs, info = env.reset(seed=3, options={"pose": (1.0, 5.0, 0.0)})
    assert info["pose"] == (1.0, 5.0, 0.0)
    sim_obs = env._sim.observe()
    n = obs["num_lines"]
    assert n == len(sim_obs.lines_robot) > 0
    np.testing.assert_array_equal(obs["lines"][:n], sim_obs.lines_robot)
    assert not obs["lines"][n:].any()
    np.testing.assert_array_equal(obs["landmarks"], sim_obs.landmarks + 1)


def test_no_landmark_world_reports_none() -> None:
    environment = RLPRNavEnv("office-nolandmarks")
    obs, _ = environment.reset(seed=0)
    space = environment.observation_space
    assert isinstance(space, gymnasium.spaces.Dict)
    landmark_space = space["landmarks"]
    assert isinstance(landmark_space, gymnasium.spaces.MultiDiscrete)
    assert landmark_space.nvec.tolist() == [1] * 7
    assert obs["landmarks"].tolist() == [0] * 7


def test_collision_terminates_with_negative_reward() -> None:
    environment = RLPRNavEnv(small_office_world())
    environment.reset(seed=0, options={"pose": (0.4, 1.0, np.pi)})  # facing the wall at x = 0
    _, reward, terminated, truncated, info = environment.step(0)
    assert reward == SimConfig().reward_collision < 0
    assert (terminated, truncated, info["status"]) == (True, False, "collision")


def test_goal_terminates_with_positive_reward() -> None:
    environment = RLPRNavEnv(small_office_world())
    environment.reset(seed=0, options={"pose": (7.0, 4.9, np.pi / 2)})  # just below the goal
    _, reward, terminated, truncated, info = environment.step(0)
    assert (reward, terminated, truncated, info["status"]) == (1.0, True, False, "goal")


def test_step_limit_truncates() -> None:
    environment = RLPRNavEnv(small_office_world(), SimConfig(step_limit=3))
    environment.reset(seed=0, options={"pose": (1.0, 1.0, 0.0)})
    ends = [environment.step(1)[2:4] for _ in range(3)]
    assert ends == [(False, False), (False, False), (False, True)]


def test_render_draws_walls_robot_and_lines(env: RLPRNavEnv) -> None:
    env.reset(seed=0, options={"pose": (1.0, 5.0, 0.0)})
    image = env.render()
    assert image is not None and image.dtype == np.uint8 and image.ndim == 3
    assert image.shape[1] == 480 and image.shape[2] == 3
    colours = {tuple(c) for c in image.reshape(-1, 3)}
    assert {(30, 30, 30), (40, 90, 220), (220, 40, 40), (190, 235, 190)} <= colours
    assert RLPRNavEnv("office").render() is None


def test_rejects_unknown_render_mode() -> None:
    with pytest.raises(ValueError, match="render_mode"):
        RLPRNavEnv("office", render_mode="human")
