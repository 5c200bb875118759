"""``reading=`` of the Gymnasium env: every named reading passes Gymnasium's env checker with
both observations, the env simulates exactly the reading's simulator, psi_r's near regions
are the reading's, and an unknown name is a ValueError naming the known ones."""

from __future__ import annotations

import warnings

import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env

from rlpr import readings
from rlpr.env import ENV_ID, RLPRLabEnv
from rlpr.kernels import rlpr_code
from rlpr.readings import DEFAULT_READING, FIRST_GUESS, get_reading, reading_names
from sim.config import SimConfig


@pytest.mark.parametrize("observation", ["rlpr", "lines"])
@pytest.mark.parametrize("name", reading_names())
def test_every_reading_passes_the_env_checker(name: str, observation: str) -> None:
    env = gymnasium.make(ENV_ID, observation=observation, reading=name, rho=10, sigma=0.8,
                         prolongation=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker warns about what it finds doubtful
        check_env(env.unwrapped)
    unwrapped = env.unwrapped
    assert isinstance(unwrapped, RLPRLabEnv)
    reading = get_reading(name)
    assert unwrapped.config == reading.sim(rho=10, sigma=0.8, prolongation=0.05,
                                           escape_actions=False)
    assert (unwrapped.reading, unwrapped.near_depth) == (name, reading.near_depth)
    env.close()


@pytest.mark.parametrize("name", reading_names())
def test_the_config_is_the_readings_sim_with_the_shortcuts(name: str) -> None:
    env = RLPRLabEnv(reading=name, escape_actions=True)
    assert env.config == get_reading(name).sim(escape_actions=True)
    assert env.action_space.n == 5  # type: ignore[attr-defined]
    assert env.config.step_limit == get_reading(name).step_limit


def test_the_default_is_the_default_reading() -> None:
    env = RLPRLabEnv()
    reading = get_reading(DEFAULT_READING)
    assert env.config == reading.sim()
    assert (env.reading, env.near_depth) == (DEFAULT_READING, reading.near_depth)


@pytest.fixture
def deep_reading(monkeypatch: pytest.MonkeyPatch) -> str:
    """A second reading whose near regions are 0.75 m deep and whose steps are longer."""
    other = FIRST_GUESS.model_copy(update={"near_depth": 0.75, "forward_step": 0.2})
    monkeypatch.setitem(readings.READINGS, "test-deep", other)
    return "test-deep"


def test_psi_r_uses_the_readings_near_depth(deep_reading: str) -> None:
    """The same poses: psi_r of each env is the project's kernel's code for its own
    near_depth, and somewhere a 0.75 m near region sees a wall a 0.5 m one does not."""
    shallow = RLPRLabEnv(observation="rlpr", reading=DEFAULT_READING)
    deep = RLPRLabEnv(observation="rlpr", reading=deep_reading)
    assert deep.near_depth == 0.75 and deep.config.forward_step == 0.2
    differ = 0
    for seed in range(40):
        shallow.reset(seed=seed)
        pose = tuple(float(v) for v in shallow._sim.pose)
        codes = []
        for env in (shallow, deep):
            _, info = env.reset(seed=seed, options={"pose": pose})
            sim = env._sim
            assert info["psi_r"] == int(rlpr_code(sim.buffers.lines, sim.num_lines, False,
                                                  env.config.robot_radius, env.near_depth))
            codes.append(info["psi_r"])
        differ += codes[0] != codes[1]
    assert differ, "a 0.75 m near region never saw a wall where a 0.5 m one did not"


def test_an_unknown_reading_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="unknown reading 'nope': expected one of") as error:
        gymnasium.make(ENV_ID, reading="nope")
    for name in reading_names():
        assert name in str(error.value)
    with pytest.raises(ValueError, match="expected the name of a reading"):
        RLPRLabEnv(reading=3)  # type: ignore[arg-type]


def test_config_and_reading_together_are_refused() -> None:
    with pytest.raises(ValueError, match="not both"):
        RLPRLabEnv(config=SimConfig(), reading=DEFAULT_READING)
    own = RLPRLabEnv(config=SimConfig(step_limit=50), rho=3)
    assert own.config.step_limit == 50 and own.config.rho == 3 and own.reading is None
    assert own.near_depth == get_reading(DEFAULT_READING).near_depth
