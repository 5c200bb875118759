"""The step-by-step agent of the visualiser learns exactly what the compiled loop learns."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.web.session.live_agent import LiveAgent
from rlpr.qlambda import LearnConfig, choose, epsilon_greedy, greedy
from rlpr.training import TrainConfig, _Runner, new_state
from sim.config import COLLISION, GOAL, RUNNING, SimConfig
from sim.loading import load_world


@pytest.mark.parametrize(("grlpr", "variant", "rho"), [
    (False, "eq1", None), (True, "eq1", None), (True, "split", 10)])
def test_live_agent_matches_the_compiled_loop(grlpr: bool, variant: str, rho: int | None) -> None:
    world = load_world("office")
    config = TrainConfig(episodes=40, seed=3, variant=variant,
                         sim=SimConfig(rho=rho), learn=LearnConfig(grlpr=grlpr))
    state = new_state(config, world)
    compiled_status = _Runner(state).learn(state, 40)

    agent = LiveAgent(world, config.sim, config.learn, variant=config.variant, seed=3)
    live_status = []
    while agent.episode < 40 or agent.episode_open:
        info = agent.step()
        assert np.isfinite(info.q).all()
        if not agent.episode_open:
            live_status.append(info.status)

    n = state.table.num_rows
    assert agent.table.num_rows == n
    np.testing.assert_array_equal(agent.table.keys[:n], state.table.keys[:n])
    np.testing.assert_array_equal(agent.table.values[:n], state.table.values[:n])
    np.testing.assert_array_equal(agent.table.coarse, state.table.coarse)
    assert live_status == list(compiled_status)


@settings(max_examples=200, deadline=None)
@given(q=st.lists(st.sampled_from([-1.0, -0.5, -0.0, 0.0, 0.25, 2.0, float("nan")]),
                  min_size=1, max_size=5),
       epsilon=st.one_of(st.none(), st.sampled_from([0.0, 0.15, 0.5, 1.0])),
       seed=st.integers(0, 2**32 - 1))
def test_choosing_in_python_draws_and_picks_as_the_kernels(q: list[float],
                                                           epsilon: float | None,
                                                           seed: int) -> None:
    # the live agent chooses in Python (a numba call with a Generator costs ~50 us): same
    # action and the same random stream after it, ties (few values: many) and NaN included
    values = np.array(q)
    ours, theirs = np.random.default_rng(seed), np.random.default_rng(seed)
    for _ in range(5):
        expected = (greedy(values, theirs) if epsilon is None
                    else epsilon_greedy(values, epsilon, theirs))
        assert choose(values, epsilon, ours) == expected
    assert ours.bit_generator.state == theirs.bit_generator.state


def test_test_mode_neither_learns_nor_grows_the_table() -> None:
    agent = LiveAgent(load_world("office"), SimConfig(), LearnConfig(grlpr=True), seed=1)
    for _ in range(200):
        agent.step()
    rows, values = agent.table.num_rows, agent.table.values.copy()
    agent.learning = False
    for _ in range(300):
        info = agent.step()
        assert info.td_error == 0.0
        assert info.status in (RUNNING, GOAL, COLLISION) or info.step > 0
    assert agent.table.num_rows == rows
    np.testing.assert_array_equal(agent.table.values[:rows], values[:rows])


def test_step_info_splits_grlpr_q_into_its_tilings() -> None:
    agent = LiveAgent(load_world("office"), SimConfig(), LearnConfig(grlpr=True), seed=2)
    for _ in range(500):
        info = agent.step()
        np.testing.assert_allclose(info.q, info.q_fine + info.q_coarse)
        assert info.q[info.greedy_action] == info.q.max()


def test_switching_learning_on_mid_episode_stores_the_current_observation() -> None:
    agent = LiveAgent(load_world("office"), SimConfig(), LearnConfig(), seed=4)
    agent.learning = False
    agent.step()  # test mode: the observation is not stored
    rows = agent.table.num_rows
    agent.learning = True
    info = agent.step()
    assert agent.table.num_rows > rows
    # every trace points at a real row (an EMPTY row, -1, would write to the table's end)
    assert (agent.traces.row[:agent.traces.length[0]] >= 0).all()
    assert agent.traces.length[0] >= 1
    assert np.isfinite(info.td_error)
