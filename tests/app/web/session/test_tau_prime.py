"""The panel's what-if switch "tau' by wall" (not the paper's; rlpr-lab reproduce eq5-cause):
the session computes psi_r's tau' bits by wall identity from then on, for the scene, the
learner and the Q map alike, keeps the switch for the learners that follow (as it keeps the
noise), and the paper's Eq. (1) is what every session starts with."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from app.web.session.inbox import SetConfig, SetTauPrime, SetVariant, SetWorld
from app.web.session.learner import Learner
from app.web.session.live_agent import LiveAgent
from app.web.session.session import Session
from app.web.session.world_view import load_world_view
from rlpr.kernels import rlpr_code
from rlpr.qlambda import LearnConfig
from sim.config import SimConfig
from sim.loading import load_world

TIMEOUT = 30


def codes(agent: LiveAgent, poses: np.ndarray) -> tuple[list[int], list[int]]:
    """psi_r at each pose, the paper's way and by wall, of the same scan."""
    piece, wall = [], []
    for x, y, theta in poses:
        agent.set_tau_prime("piece")
        agent.start_episode((x, y, theta))
        piece.append(agent._observe_key())
        agent.set_tau_prime("wall")
        wall.append(agent._observe_key())
    return piece, wall


def free_poses(n: int, seed: int) -> np.ndarray:
    agent = LiveAgent(load_world("office"), SimConfig(), LearnConfig(), seed=seed)
    out = []
    for _ in range(n):
        agent.start_episode()  # a random start: in free space
        out.append(agent.sim.pose.copy())
    return np.array(out)


def test_by_wall_keeps_the_bits_holes_turn_off_and_changes_nothing_else() -> None:
    poses = free_poses(150, 1)
    noisy = LiveAgent(load_world("office"), SimConfig(rho=20), LearnConfig(), variant="split",
                      seed=2)
    piece, wall = codes(noisy, poses)
    assert all(w & p == p for p, w in zip(piece, wall, strict=True))  # every paper bit kept
    near = 0b11111 << 8  # tau(R9..R13) of the split variant: the paper's
    assert all(w & near == p & near for p, w in zip(piece, wall, strict=True))
    assert sum(p != w for p, w in zip(piece, wall, strict=True)) > 20  # holes did clear bits
    b = noisy.sim.buffers  # the agent's code is the paper's kernel when the switch is off
    noisy.set_tau_prime("piece")
    assert noisy._observe_key() == int(rlpr_code(b.lines, noisy.sim.num_lines, True, 0.25,
                                                 noisy.repr.near_depth))
    perfect = LiveAgent(load_world("office"), SimConfig(), LearnConfig(), variant="split",
                        seed=2)
    same_piece, same_wall = codes(perfect, poses)
    assert same_piece == same_wall  # perfect lines: one piece a wall, nothing to keep


@pytest.fixture
def session() -> Iterator[Session]:
    session = Session("tau", load_world_view("office"), seed=4)
    session.start()
    try:
        yield session
    finally:
        session.close()


def test_the_session_keeps_the_switch_for_the_learners_that_follow(session: Session) -> None:
    assert session.state.tau_prime == "piece"  # the paper's, always at first
    session.send(SetConfig(session.state.sim.model_copy(update={"rho": 20})))
    state = session.send(SetTauPrime("wall")).result(TIMEOUT)
    assert state.tau_prime == "wall"
    state = session.send(SetVariant("split")).result(TIMEOUT)  # a new, empty learner
    assert (state.variant, state.tau_prime) == ("split", "wall")
    state = session.send(SetWorld(load_world_view("loop"))).result(TIMEOUT)
    assert (state.world, state.tau_prime) == ("loop", "wall")
    # what the scene shows is the switch's code
    shown = session.call(Learner.current_rlpr).result(TIMEOUT)
    by_piece = session.call(lambda learner: int(rlpr_code(
        learner.agent.sim.buffers.lines, learner.agent.sim.num_lines, True, 0.25,
        learner.near_depth))).result(TIMEOUT)
    assert shown & by_piece == by_piece
    assert session.send(SetTauPrime("piece")).result(TIMEOUT).tau_prime == "piece"
