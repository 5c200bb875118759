"""The registered Gymnasium id with the RLPR observation: every combination of the keyword
arguments passes Gymnasium's env checker, vector envs (sync and async), and psi_r is the
project's own RLPR code of the lines the robot detects."""

from __future__ import annotations

import itertools
import warnings
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

from rlpr.env import ENV_ID, RLPRLabEnv
from rlpr.kernels import rlpr_code
from rlpr.regions import DEFAULT_NEAR_DEPTH, num_bits
from sim.config import SimConfig
from sim.loading import WORLDS_DIR, list_worlds

COMBINATIONS = list(itertools.product(
    list_worlds(), ("lines", "rlpr"), ("eq1", "split"), (None, 10), (1.0, 0.6), (0.0, 0.05),
    (False, True)))


@pytest.mark.parametrize(("world", "observation", "variant", "rho", "sigma", "prolongation",
                          "escape_actions"), COMBINATIONS)
def test_every_combination_passes_the_env_checker(
    world: str, observation: str, variant: str, rho: int | None, sigma: float,
    prolongation: float, escape_actions: bool,
) -> None:
    env = gymnasium.make(ENV_ID, world=world, observation=observation, variant=variant,
                         rho=rho, sigma=sigma, prolongation=prolongation,
                         escape_actions=escape_actions)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker warns about what it finds doubtful
        check_env(env.unwrapped)
    config = env.unwrapped.config
    assert (config.rho, config.sigma, config.prolongation, config.escape_actions) == (
        rho, sigma, prolongation, escape_actions)
    assert env.action_space == spaces.Discrete(5 if escape_actions else 3)
    env.close()


def test_the_rlpr_observation_is_a_dict_of_landmarks_and_bits() -> None:
    env = gymnasium.make(ENV_ID, observation="rlpr", variant="split")
    space = env.observation_space
    assert isinstance(space, spaces.Dict) and set(space.spaces) == {"landmarks", "psi_r"}
    assert isinstance(space["landmarks"], spaces.MultiDiscrete)
    assert space["landmarks"].shape == (7,)  # one entry per scan
    assert space["psi_r"] == spaces.MultiBinary(num_bits("split"))
    obs, info = env.reset(seed=4)
    assert space.contains(obs)
    bits = obs["psi_r"]
    assert int(sum(int(b) << k for k, b in enumerate(bits))) == info["psi_r"]


@pytest.mark.parametrize("variant", ["eq1", "split"])
def test_psi_r_is_the_rlpr_code_of_the_detected_lines(variant: str) -> None:
    # the same seed drives both observation kinds through the same episode
    lines = RLPRLabEnv("office", observation="lines", rho=10, variant=variant)
    rlpr = RLPRLabEnv("office", observation="rlpr", rho=10, variant=variant)
    raw, _ = lines.reset(seed=7)
    obs, info = rlpr.reset(seed=7)
    actions = np.random.default_rng(1).integers(0, 3, 150)
    seen = set()
    for action in actions:
        code = int(rlpr_code(raw["lines"], raw["num_lines"], variant == "split", 0.25,
                             DEFAULT_NEAR_DEPTH))
        assert info["psi_r"] == code
        assert obs["psi_r"].tolist() == [code >> k & 1 for k in range(num_bits(variant))]
        np.testing.assert_array_equal(obs["landmarks"], raw["landmarks"])
        seen.add(code)
        raw, _, done, cut, _ = lines.step(action)
        obs, _, done2, cut2, info = rlpr.step(action)
        assert (done, cut) == (done2, cut2)
        if done or cut:
            raw, _ = lines.reset()
            obs, info = rlpr.reset()
    assert len(seen) > 5  # the walk saw many different RLPR states


def test_a_world_file_and_a_full_config_are_accepted() -> None:
    env = gymnasium.make(ENV_ID, world=str(WORLDS_DIR / "floor.json"),
                         config=SimConfig(rho=5, sigma=0.9), sigma=0.7, observation="rlpr")
    unwrapped = env.unwrapped
    assert isinstance(unwrapped, RLPRLabEnv)
    assert unwrapped.world.name == "floor"
    assert (unwrapped.config.rho, unwrapped.config.sigma) == (5, 0.7)  # sigma= overrides


def test_the_module_prefixed_id_imports_the_registering_module() -> None:
    env = gymnasium.make(f"rlpr.env:{ENV_ID}", observation="rlpr")
    assert isinstance(env.unwrapped, RLPRLabEnv)


@pytest.mark.parametrize("mode", ["sync", "async"])
@pytest.mark.parametrize("observation", ["lines", "rlpr"])
def test_vector_envs(mode: str, observation: str) -> None:
    envs = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode,
                              observation=observation, rho=10)
    try:
        obs, _ = envs.reset(seed=3)
        assert envs.observation_space.contains(obs)
        assert obs["landmarks"].shape == (2, 7)
        for _ in range(30):
            obs, reward, terminated, truncated, _ = envs.step(envs.action_space.sample())
            assert envs.observation_space.contains(obs)
            assert reward.shape == terminated.shape == truncated.shape == (2,)
        if observation == "rlpr":
            assert obs["psi_r"].shape == (2, num_bits("eq1"))
    finally:
        envs.close()


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"observation": "pixels"}, "observation: expected 'lines' or 'rlpr'"),
    ({"variant": "eq2"}, "variant: expected 'eq1' or 'split'"),
    ({"rho": -1}, "rho"),
    ({"sigma": 1.5}, "sigma"),
    ({"world": "no-such-world"}, "no-such-world"),
])
def test_bad_arguments_say_what_is_wrong(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        gymnasium.make(ENV_ID, **kwargs)
