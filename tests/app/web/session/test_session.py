"""A session's thread: commands apply in order, steps move the robot, frames stay <= 30 Hz; the
learner (learn and test mode, variants, worlds, adopted policies); the controller (background
training on a copy, save and load, transfer)."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from app.web.panel.controller import CurvePoint, SessionController, TrainingListener
from app.web.panel.view import status_html
from app.web.session.inbox import (
    AdoptPolicy,
    Pause,
    Play,
    Reset,
    SetConfig,
    SetLearnConfig,
    SetLearning,
    SetSpeed,
    SetVariant,
    SetView,
    SetWorld,
    Step,
)
from app.web.session.job_pool import JobPool
from app.web.session.learner import Learner
from app.web.session.qmap import compute_q_map
from app.web.session.session import Session
from app.web.session.session_state import Frame
from app.web.session.world_view import WorldView, load_world_view
from rlpr.observation import describe_bits
from rlpr.qlambda import LearnConfig
from rlpr.qtable import new_table
from sim.config import SimConfig
from sim.kernels.robot import clearance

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


def test_a_new_table_counts_its_own_episodes_and_another_world_keeps_counting(
        session: Session, office: WorldView) -> None:
    """A demo switch showed "episode 23" for a policy just adopted (its goals and collisions,
    and its live curve, started again; its episode count did not)."""
    for _ in range(3):
        session.send(Reset()).result(TIMEOUT)
    assert session.state.episode == 4
    loop = load_world_view("loop")
    state = session.send(SetWorld(loop)).result(TIMEOUT)
    assert state.episode == 5  # the same table, driven in another world: its episodes go on
    table = new_table(8, 3, 1 << 11)
    state = session.send(AdoptPolicy(table, "eq1", False, "adopted", learning=False)).result(
        TIMEOUT)
    assert state.episode == 1 and state.goals == 0 and state.collisions == 0
    state = session.send(SetVariant("split")).result(TIMEOUT)
    assert state.episode == 1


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
    # The hard bound: the clock's frames never come faster than 30 Hz, over whatever time
    # the frames really spanned. On top of them come the frames that answer the three
    # commands (painted at once, outside the clock), and one for the publish times, which
    # trail the frame's start by its build time (longer for the first frames, under load).
    span = float(np.sum(gaps))
    commands = 3
    assert published - 1 <= 30 * span + commands + 1, (published, span)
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


# --- the learner in the session ---------------------------------------------------------


NEXT_TO_WALL = (3.0, 4.5, 0.0)  # office: heading +x, the wall y = 4 is 0.5 m to the right


def test_learn_mode_learns_and_test_mode_does_not(session: Session) -> None:
    learned = session.send(Step(300)).result(TIMEOUT)
    assert learned.learning and learned.observations > 0
    session.send(SetLearning(False)).result(TIMEOUT)
    before = session.call(lambda learner: learner.agent.table.values.copy()).result(TIMEOUT)
    tested = session.send(Step(300)).result(TIMEOUT)
    after = session.call(lambda learner: learner.agent.table.values.copy()).result(TIMEOUT)
    assert not tested.learning
    assert tested.observations == learned.observations
    np.testing.assert_array_equal(before, after)


def test_reset_at_a_pose_next_to_a_wall_sets_the_near_right_bit(session: Session) -> None:
    state = session.send(Reset(NEXT_TO_WALL)).result(TIMEOUT)
    assert state.pose == NEXT_TO_WALL
    code = session.call(lambda learner: learner.current_rlpr()).result(TIMEOUT)
    bits = dict(describe_bits("eq1", code))
    assert bits["tau(R9)"] and bits["tau(R10)"]
    assert not (bits["tau(R11)"] or bits["tau(R12)"] or bits["tau(R13)"])


def test_settings_reach_the_learner(session: Session) -> None:
    learn = LearnConfig(epsilon=0.5, alpha=0.2, grlpr=True)
    state = session.send(SetLearnConfig(learn)).result(TIMEOUT)
    assert state.learn == learn
    state = session.send(SetConfig(SimConfig(rho=12, sigma=0.7))).result(TIMEOUT)
    assert (state.sim.rho, state.sim.sigma) == (12, 0.7)


def test_a_new_variant_is_a_new_learner_and_a_new_world_keeps_the_table(
    session: Session,
) -> None:
    rows = session.send(Step(200)).result(TIMEOUT).observations
    moved = session.send(SetWorld(load_world_view("office-angled"))).result(TIMEOUT)
    # the table is kept; the first observation in the new world may be a new row
    assert moved.world == "office-angled" and moved.observations in (rows, rows + 1)
    split = session.send(SetVariant("split")).result(TIMEOUT)
    # a new, empty table (holding at most the first observation of the new episode)
    assert split.variant == "split" and split.observations <= 1 and split.policy == "new learner"
    assert session.send(Step(20)).result(TIMEOUT).total_steps > split.total_steps


def test_adopting_a_policy_replaces_the_table(session: Session) -> None:
    table = new_table(8, 3, 1 << 11, rows=16)
    table.init[:, 0] = 1.0  # an "rlpr-only" table: every observation says forward
    state = session.send(AdoptPolicy(table, "eq1", False, "test policy", learning=False)).result(
        TIMEOUT)
    assert (state.policy, state.policy_kind, state.learning) == ("test policy", "rlpr-only", False)
    fine, _ = session.call(lambda learner: learner.current_q()).result(TIMEOUT)
    assert list(fine) == [1.0, 0.0, 0.0]


def test_frames_carry_what_the_views_draw(office: WorldView) -> None:
    frames: list[Frame] = []
    session = Session("views", office, seed=2, config=SimConfig(rho=10, sigma=0.5))
    session.set_publisher(frames.append)
    session.start()
    try:
        session.send(SetView(q_map=True, traces=True)).result(TIMEOUT)
        session.send(Step(30)).result(TIMEOUT)
        deadline = time.monotonic() + TIMEOUT
        while not any(f.q_map is not None for f in frames) and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        session.close()
    frame = frames[-1]
    assert frame.observation is not None and len(frame.observation.lines_world) > 0
    assert frame.heat is not None and frame.view.traces
    q_map = next(f.q_map for f in frames if f.q_map is not None)
    assert q_map is not None and len(q_map.centres) > 100


def test_the_q_map_covers_free_cells_only(office: WorldView) -> None:
    learner = Learner.create(office, SimConfig(), LearnConfig(), variant="eq1", seed=0)
    q_map = compute_q_map(learner, heading=0.0)
    assert not q_map.known.any()  # nothing learned yet: no values anywhere
    walls = office.arrays.walls
    for x, y in q_map.centres[::25]:
        assert clearance(x, y, walls) > SimConfig().robot_radius


# --- the controller: background training, policies, transfer ---------------------------


@pytest.fixture
def controlled(office: WorldView, tmp_path: Path) -> Iterator[tuple[Session, SessionController]]:
    session = Session("ctl", office, seed=4)
    session.start()
    pool = JobPool(1)
    listener = Recorder()
    yield session, SessionController(session, pool, tmp_path / "data", listener)
    pool.close()
    session.close()


class Recorder(TrainingListener):
    def __init__(self) -> None:
        self.messages: list[str] = []
        self.curves: list[int] = []

    def training_progress(self, fraction: float, message: str) -> None:
        self.messages.append(message)

    def training_curve(self, points: list[CurvePoint]) -> None:
        self.curves.append(len(points))


def test_background_training_trains_a_copy_then_the_session_adopts_it(
    controlled: tuple[Session, SessionController],
) -> None:
    session, controller = controlled
    live_table = session.call(lambda learner: learner.agent.table).result(TIMEOUT)
    job = controller.train(100)
    trained = job.result(60)
    assert trained is not live_table  # never the live learner's arrays
    deadline = time.monotonic() + TIMEOUT
    while not session.state.policy.startswith("trained") and time.monotonic() < deadline:
        time.sleep(0.05)
    assert session.state.observations == trained.num_rows > 0
    assert [p.episode for p in controller.curve] == [100]
    assert controller.listener.curves == [1]  # type: ignore[attr-defined]


def test_save_and_load_a_policy(controlled: tuple[Session, SessionController]) -> None:
    session, controller = controlled
    rows = session.send(Step(400)).result(TIMEOUT).observations
    path = controller.save("office-live")
    assert path.endswith("policies/office-live.npz")
    assert controller.policy_names() == ["office-live"]
    with pytest.raises(ValueError, match="expected 1 to 64 characters"):
        controller.save("../escape")
    session.send(SetVariant("split")).result(TIMEOUT)
    assert session.state.observations <= 1
    assert controller.load("office-live") == "policy office-live (tabular)"
    state = session.state
    assert state.variant == "eq1"
    assert state.observations in (rows, rows + 1)  # + the new episode's first observation


def test_transfer_drives_the_transferred_policy_in_the_target_world(
    controlled: tuple[Session, SessionController],
) -> None:
    session, controller = controlled
    with pytest.raises(ValueError, match="nothing learned yet"):
        controller.transfer("floor", "eq5")
    session.send(Step(1500)).result(TIMEOUT)
    with pytest.raises(ValueError, match="GRLPR"):
        controller.transfer("floor", "ad-hoc")
    result = controller.transfer("floor", "eq5")
    assert result.target == "floor" and 0.0 < result.conf <= 2.0
    assert 0 < result.codes_with_data <= result.num_codes == 1 << 11
    state = session.state
    assert (state.world, state.learning, state.playing) == ("floor", False, True)
    assert state.policy_kind == "rlpr-only"
    path = controller.save("transferred")  # an rlpr-only policy saves and loads as one
    assert controller.load("transferred") == "policy transferred (rlpr-only)"
    assert path.endswith("transferred.npz")


def test_the_status_line_is_escaped_html_of_the_session(session: Session) -> None:
    # the panel's status is HTML (viser parses markdown anew at every change): names that
    # come from files and people are text, never markup
    state = session.state.model_copy(update={"world": "<b>lab</b> & co", "policy": "x<y"})
    status = status_html(state)
    assert "&lt;b&gt;lab&lt;/b&gt; &amp; co" in status and "policy: x&lt;y" in status
    assert "<b>lab</b>" not in status
    assert f"episode {state.episode} · step {state.steps}" in status
    assert f"sigma {state.sim.sigma:.2f}" in status
