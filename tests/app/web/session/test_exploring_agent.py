"""Exploring by hand: placing the robot senses there without a step or an update, frozen
noise gives the same scan again, a person's actions are the simulator's noisy actions and
learn only when asked (sim/placement.py, app/web/session/exploring_agent.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.web.session.exploring_agent import ExploringAgent
from rlpr.kernels import rlpr_code
from rlpr.qlambda import LearnConfig
from sim.config import COLLISION, RUNNING, SimConfig
from sim.loading import load_world
from sim.placement import freeze, sense_at
from sim.simulator import Simulator

NEXT_TO_WALL = (3.0, 4.5, 0.0)  # office: heading +x, the wall y = 4 is 0.5 m to the right
CENTRED = (3.0, 5.0, 0.0)  # the middle of the 2 m corridor
TAU_R9 = 1 << 6  # Eq. (1): bit 6 = tau(R9), near right


def rng_state(sim: Simulator) -> object:
    return sim.rng.bit_generator.state


@pytest.mark.parametrize("merge_collinear", [False, True])
def test_frozen_noise_gives_the_same_scan_again_and_draws_nothing(
        merge_collinear: bool) -> None:
    sim = Simulator(load_world("office"), SimConfig(rho=20, sigma=0.5,
                                                    merge_collinear=merge_collinear), seed=2)
    sim.reset(NEXT_TO_WALL)
    lines, landmarks = sim.buffers.lines[:sim.num_lines].copy(), sim.buffers.landmarks.copy()
    frozen = freeze(sim)
    sense_at(sim, (5.0, 5.1, 0.3))  # fresh noise elsewhere
    before = rng_state(sim)
    sense_at(sim, NEXT_TO_WALL, frozen)
    assert rng_state(sim) == before  # no random draw
    np.testing.assert_array_equal(sim.buffers.lines[:sim.num_lines], lines)
    np.testing.assert_array_equal(sim.buffers.landmarks, landmarks)


@pytest.mark.parametrize("merge_collinear", [False, True])
def test_frozen_holes_stay_where_they_are_in_the_world(merge_collinear: bool) -> None:
    sim = Simulator(load_world("office"), SimConfig(rho=30, merge_collinear=merge_collinear),
                    seed=5)
    sim.reset(CENTRED)
    frozen = freeze(sim)
    pieces_before = sim.buffers.lines_world[:sim.num_lines].copy()
    sense_at(sim, (3.0, 5.0, math.pi / 3), frozen)  # turned on the spot: the same world pieces
    np.testing.assert_allclose(sim.buffers.lines_world[:sim.num_lines], pieces_before)
    sense_at(sim, (3.0, 5.0, math.pi / 3))  # fresh noise: other holes
    assert sim.buffers.lines_world[:sim.num_lines].shape != pieces_before.shape or not \
        np.allclose(sim.buffers.lines_world[:sim.num_lines], pieces_before)


def agent(learning: bool = True, **sim: object) -> ExploringAgent:
    a = ExploringAgent(load_world("office"), SimConfig.model_validate(sim), LearnConfig(),
                       seed=1)
    a.learning = learning
    a.start_episode(CENTRED)
    return a


def test_placing_senses_there_without_a_step() -> None:
    a = agent()
    for _ in range(5):
        a.step()
    steps, episode = a.sim.steps, a.episode
    values = a.table.values.copy()
    a.place(NEXT_TO_WALL)
    assert tuple(a.sim.pose) == NEXT_TO_WALL
    assert (a.sim.steps, a.episode, a.sim.status) == (steps, episode, RUNNING)
    assert a.traces.length[0] == 0  # no update reaches across the jump
    np.testing.assert_array_equal(a.table.values[:len(values)], values[:len(values)])
    code = int(rlpr_code(a.sim.buffers.lines, a.sim.num_lines, False, 0.25, 0.5))
    assert code & TAU_R9
    a.place(CENTRED)
    code = int(rlpr_code(a.sim.buffers.lines, a.sim.num_lines, False, 0.25, 0.5))
    assert not code & TAU_R9


def test_placing_after_a_collision_goes_on_from_there() -> None:
    a = agent()
    a.place((0.32, 5.0, math.pi))  # facing the wall at x = 0
    info = a.step(0)
    assert info.status == COLLISION and not a.episode_open
    a.place(CENTRED)
    assert a.episode_open and a.sim.status == RUNNING


def test_turning_keeps_the_position() -> None:
    a = agent()
    a.turn(math.pi / 2)
    x, y, theta = a.sim.pose
    assert (x, y) == CENTRED[:2] and theta == pytest.approx(math.pi / 2)


def test_a_hand_step_is_the_person_s_action_and_learns_only_when_asked() -> None:
    a = agent(learning=True)
    a.place((0.32, 5.0, math.pi))  # facing the wall at x = 0: forward collides
    before = a.table.values.copy()
    info = a.step(0)  # learn defaults to off for a person's step
    assert (info.action, info.status, info.td_error) == (0, COLLISION, 0.0)
    np.testing.assert_array_equal(a.table.values[:len(before)], before[:len(before)])
    assert a.learning  # the agent's own mode is untouched
    a.place((0.32, 5.0, math.pi))
    info = a.step(0, learn=True)
    assert info.td_error < 0  # the collision's -1 reached Q(o, forward)
    assert a.table.values[:a.table.num_rows, 0].min() < 0


def test_a_hand_step_in_test_mode_can_learn_too() -> None:
    a = agent(learning=False)
    a.place((0.32, 5.0, math.pi))
    rows = a.table.num_rows
    info = a.step(0, learn=True)
    assert info.td_error < 0 and a.table.num_rows > rows
    assert not a.learning


def test_frozen_noise_is_kept_while_placing_and_renewed_by_steps() -> None:
    a = agent(rho=20)
    a.freeze_noise(True)
    lines = a.sim.buffers.lines_world[:a.sim.num_lines].copy()
    a.place((3.2, 5.0, 0.4))
    a.place(CENTRED)
    np.testing.assert_array_equal(a.sim.buffers.lines_world[:a.sim.num_lines], lines)
    a.step(0)  # a step draws new noise, which is then the one kept
    kept = a.sim.buffers.lines_world[:a.sim.num_lines].copy()
    x, y, theta = (float(v) for v in a.sim.pose)
    a.place((x, y, theta))
    np.testing.assert_array_equal(a.sim.buffers.lines_world[:a.sim.num_lines], kept)
    a.freeze_noise(False)
    assert not a.noise_frozen


def test_bad_hand_input_is_refused_with_a_message() -> None:
    a = agent()
    with pytest.raises(ValueError, match=r"action must be in 0\.\.2"):
        a.step(7)
    with pytest.raises(ValueError, match="finite"):
        a.place((math.nan, 1.0, 0.0))
