"""A session's thread: commands apply in order, steps move the robot, frames stay <= 30 Hz."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest

from app.web.session import Frame, Pause, Play, Reset, Session, SetConfig, SetSpeed, Step
from app.web.worlds import WorldView, load_world_view

TIMEOUT = 10.0


@pytest.fixture(scope="module")
def office() -> WorldView:
    return load_world_view("office")


@pytest.fixture
def session(office: WorldView) -> Iterator[Session]:
    session = Session("test", office, seed=3)
    session.start()
    yield session
    session.close()


def test_step_moves_the_robot_and_counts(session: Session) -> None:
    before = session.state
    after = session.send(Step(3)).result(TIMEOUT)
    assert after.total_steps == 3
    assert after.pose != before.pose
    assert after.status in ("running", "goal", "collision", "timeout")


def test_same_seed_same_path(office: WorldView) -> None:
    poses = []
    for _ in range(2):
        session = Session("twin", office, seed=11)
        session.start()
        try:
            poses.append(session.send(Step(40)).result(TIMEOUT).pose)
        finally:
            session.close()
    assert poses[0] == poses[1]


def test_reset_starts_a_new_episode(session: Session) -> None:
    session.send(Step(2)).result(TIMEOUT)
    state = session.send(Reset()).result(TIMEOUT)
    assert state.episode == 2
    assert state.steps == 0
    assert state.episode_return == 0.0


def test_play_runs_at_the_chosen_speed_and_pause_stops(session: Session) -> None:
    session.send(SetSpeed(20.0)).result(TIMEOUT)
    session.send(Play()).result(TIMEOUT)
    time.sleep(1.0)
    paused = session.send(Pause()).result(TIMEOUT)
    assert 10 <= paused.total_steps <= 30, paused.total_steps
    time.sleep(0.3)
    assert session.state.total_steps == paused.total_steps
    assert not paused.playing


def test_frames_are_throttled_while_stepping_flat_out(office: WorldView) -> None:
    frames: list[Frame] = []
    times: list[float] = []
    lock = threading.Lock()

    def publish(frame: Frame) -> None:
        with lock:
            frames.append(frame)
            times.append(time.monotonic())

    session = Session("fast", office, seed=5, frame_rate=30.0)
    session.set_publisher(publish)
    session.start()
    try:
        session.send(SetSpeed(None)).result(TIMEOUT)
        session.send(Play()).result(TIMEOUT)
        time.sleep(1.5)
        state = session.send(Pause()).result(TIMEOUT)
    finally:
        session.close()
    with lock:
        published = len(frames)
        gaps = np.diff(times)
    # the hard bound: never above 30 Hz, over whatever time the frames really spanned
    span = float(np.sum(gaps))
    assert published - 1 <= 30 * span + 2, (published, span)
    # Loose lower bounds: the cores are shared with other work while the tests run.
    assert published >= 5, published  # the clients do get a stream of frames
    assert state.total_steps > 5 * published, (state.total_steps, published)  # not frame-bound


def test_set_config_reaches_the_simulator(session: Session) -> None:
    config = session.config.model_copy(update={"sigma": 0.5})
    session.send(SetConfig(config)).result(TIMEOUT)
    assert session.config.sigma == 0.5
    assert session.send(Step()).result(TIMEOUT).total_steps == 1


def test_commands_after_close_are_cancelled_at_once(office: WorldView) -> None:
    session = Session("closed", office)
    session.start()
    session.close()
    assert session.send(Step()).cancelled()
