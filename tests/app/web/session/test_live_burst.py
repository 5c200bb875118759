"""A compiled burst of live steps is exactly that many steps taken one at a time.

The visualiser's sessions take the steps that fall due between two frames in one call of
``LiveAgent.run`` instead of one Python call a step (numba's argument handling made most of
a step's cost). Everything a person can see must stay the same: where the robot goes, what
it learns, the random stream, the last step's Q-values and the trail.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.web.session.exploring_agent import ExploringAgent
from app.web.session.inbox import Step
from app.web.session.learner import Learner
from app.web.session.live_agent import MAX_BURST, LiveAgent, StepInfo
from app.web.session.session import Session
from app.web.session.world_view import load_world_view
from rlpr.qlambda import LearnConfig
from sim.config import RUNNING, SimConfig
from sim.loading import load_world

SETTINGS = [  # (variant, grlpr, sim, tau')
    ("eq1", True, SimConfig(), "piece"),
    ("split", True, SimConfig(rho=3, sigma=0.2), "piece"),
    ("eq1", False, SimConfig(prolongation=0.05), "piece"),
    ("split", False, SimConfig(rho=20), "wall"),  # the what-if switch of the panel
]


def assert_same_info(ours: StepInfo, theirs: StepInfo) -> None:
    for f in dataclasses.fields(StepInfo):
        a, b = getattr(ours, f.name), getattr(theirs, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=f.name)
        else:
            assert a == b, f.name


def assert_same_agent(ours: LiveAgent, theirs: LiveAgent) -> None:
    n = theirs.table.num_rows
    assert ours.table.num_rows == n
    np.testing.assert_array_equal(ours.table.keys[:n], theirs.table.keys[:n])
    np.testing.assert_array_equal(ours.table.values[:n], theirs.table.values[:n])
    np.testing.assert_array_equal(ours.table.coarse, theirs.table.coarse)
    for a, b in zip(ours.traces, theirs.traces, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ours.sim.pose, theirs.sim.pose)
    assert (ours.sim.steps, ours.sim.status, ours.sim.num_lines, ours.episode,
            ours.episode_open) == (theirs.sim.steps, theirs.sim.status, theirs.sim.num_lines,
                                   theirs.episode, theirs.episode_open)
    assert ours.sim.rng.bit_generator.state == theirs.sim.rng.bit_generator.state


def agent_pair(index: int, seed: int) -> tuple[ExploringAgent, ExploringAgent]:
    variant, grlpr, sim, tau_prime = SETTINGS[index]
    world = load_world("office")
    pair = tuple(ExploringAgent(world, sim, LearnConfig(grlpr=grlpr), variant=variant,
                                seed=seed) for _ in range(2))
    for agent in pair:
        agent.set_tau_prime(tau_prime)  # type: ignore[arg-type]
    return pair  # type: ignore[return-value]


@settings(max_examples=12, deadline=None)
@given(index=st.integers(0, len(SETTINGS) - 1), seed=st.integers(0, 2**16),
       bursts=st.lists(st.tuples(st.integers(-1, 40), st.booleans()), min_size=1,
                       max_size=60))
def test_a_burst_is_the_steps_one_at_a_time(index: int, seed: int,
                                           bursts: list[tuple[int, bool]]) -> None:
    burster, stepper = agent_pair(index, seed)
    for n, learning in bursts:
        burster.learning = stepper.learning = learning
        before = stepper.sim.pose[:2].copy() if stepper.episode_open else None
        burst = burster.run(n)
        assert 1 <= burst.taken <= max(1, n)
        infos, path = [], []
        for _ in range(burst.taken):
            if before is None:  # run() starts an episode that has ended, as step() does
                stepper.start_episode()
                before = stepper.sim.pose[:2].copy()
            infos.append(stepper.step())
            path.append(stepper.sim.pose[:2].copy())
        assert_same_info(burst.last, infos[-1])
        np.testing.assert_array_equal(burst.before[0], before)
        np.testing.assert_array_equal(burst.after, np.array(path))
        np.testing.assert_array_equal(burst.before[1:], burst.after[:-1])
        np.testing.assert_array_equal(burst.actions, [i.action for i in infos])
        np.testing.assert_array_equal(burst.rewards, [i.reward for i in infos])
        np.testing.assert_array_equal(burst.keys, [(*i.landmarks, i.rlpr) for i in infos])
        # a burst ends with its episode, and only then before n
        ended = [i.status != RUNNING for i in infos]
        assert not any(ended[:-1])
        assert burst.taken == max(1, n) or ended[-1]
        assert burster.episode_open == (not ended[-1])
        assert_same_agent(burster, stepper)


def test_a_long_burst_is_cut_to_a_bounded_record_and_a_session_takes_all_its_steps() -> None:
    agent = LiveAgent(load_world("office"), SimConfig(), LearnConfig(epsilon=0.0), seed=1)
    agent.learning = False  # greedy in an empty table: long episodes
    assert 1 <= agent.run(10**9).taken <= MAX_BURST
    # Step(count) in bursts of at most MAX_BURST is count single steps (episode starts count)
    count = 3 * MAX_BURST + 5
    sessions = [Session(f"s{i}", load_world_view("office"), seed=2) for i in range(2)]
    for session in sessions:
        session.start()
    try:
        before = sessions[0].state
        once = sessions[0].send(Step(count)).result(timeout=60)
        # each of the count is a step or, after an episode ended, the start of the next one
        assert (once.total_steps - before.total_steps) + (once.episode - before.episode) == count
        for _ in range(count):
            singly = sessions[1].send(Step(1)).result(timeout=60)
        assert (once.total_steps, once.episode, once.pose, once.goals, once.collisions) == \
            (singly.total_steps, singly.episode, singly.pose, singly.goals, singly.collisions)
        assert once.total_steps > MAX_BURST
    finally:
        for session in sessions:
            session.close()


def test_test_mode_bursts_neither_learn_nor_grow_the_table() -> None:
    agent = LiveAgent(load_world("office"), SimConfig(), LearnConfig(grlpr=True), seed=1)
    for _ in range(30):
        agent.run(20)
    rows, values, table = agent.table.num_rows, agent.table.values.copy(), agent.table
    agent.learning = False
    for _ in range(40):
        assert agent.run(20).last.td_error == 0.0
    assert agent.table is table and agent.table.num_rows == rows
    np.testing.assert_array_equal(agent.table.values[:rows], values[:rows])


def test_with_frozen_noise_a_burst_is_one_step_that_keeps_its_scan() -> None:
    burster, stepper = agent_pair(1, 5)
    for agent in (burster, stepper):
        agent.start_episode()
        agent.freeze_noise(True)
    burst = burster.run(10)
    assert burst.taken == 1
    assert_same_info(burst.last, stepper.step())
    assert_same_agent(burster, stepper)
    assert burster.noise_frozen


@pytest.mark.parametrize("max_trail", [2000, 7])
def test_a_learner_s_burst_leaves_its_trail_and_tallies_as_steps_do(max_trail: int) -> None:
    world = load_world_view("office")
    learners = [Learner.create(world, SimConfig(), LearnConfig(), variant="eq1", seed=9)
                for _ in range(2)]
    burster, stepper = learners
    sizes = np.random.default_rng(0).integers(1, 30, 150)
    for n in sizes:
        burst = burster.run(int(n), max_trail)
        for _ in range(burst.taken):
            stepper.step(max_trail)
        assert burster.trail == stepper.trail
        assert burster.steps == stepper.steps
        assert burster.trail_start == stepper.trail_start
        assert (burster.goals, burster.collisions) == (stepper.goals, stepper.collisions)
        assert burster.last is not None and stepper.last is not None
        assert_same_info(burster.last, stepper.last)
    assert burster.goals + burster.collisions > 10  # episodes did end along the way
