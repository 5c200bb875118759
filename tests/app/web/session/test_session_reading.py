"""The web visualiser under a named reading, without a browser: ``serve --reading`` and the
settings check the name; a session simulates, sees and learns under its reading; switching
the reading restarts learning and keeps world, noise and learner settings; a policy or demo
policy trained under another reading switches the session to it; the REST API reports the
reading and switches it, with a clear 422 for a bad name.

Only one reading ships today, so the tests add a second one (``test-deep``: the first guess
with 0.75 m near regions, longer steps and GRLPR's "each" step) to READINGS, in this process.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError

from app.cli import main
from app.storage import Storage
from app.web import WebSettings, create_app
from app.web.panel.controller import SessionController, TrainingListener
from app.web.session.inbox import (
    AdoptPolicy,
    SetConfig,
    SetLearnConfig,
    SetLearning,
    SetReading,
    SetVariant,
    Step,
)
from app.web.session.job_pool import JobPool
from app.web.session.learner import Learner
from app.web.session.session import Session
from app.web.session.session_reading import learn_under, policy_reading, sim_under
from app.web.session.setup import Noise, Setup
from app.web.session.world_view import WorldView, load_world_view
from app.web.teaching.stage import Stage, demo_policy_names, demo_policy_reading
from repro.demo_policies import DEMOS_DIR
from rlpr import readings
from rlpr.evaluation import load_any_policy_with_meta
from rlpr.qlambda import LearnConfig
from rlpr.qtable import new_table
from rlpr.readings import DEFAULT_READING, READINGS, get_reading, reading_names
from sim.config import SimConfig

TIMEOUT = 10.0
OTHER = "test-deep"
TOKEN = "present"


@pytest.fixture(scope="module")
def office() -> WorldView:
    return load_world_view("office")


@pytest.fixture
def other(monkeypatch: pytest.MonkeyPatch) -> str:
    """A second reading, differing from the default in the simulator, the regions and the
    learner."""
    base = get_reading(DEFAULT_READING)
    monkeypatch.setitem(readings.READINGS, OTHER, base.model_copy(update={
        "near_depth": 0.75 if base.near_depth != 0.75 else 0.5,
        "forward_step": 0.2 if base.forward_step != 0.2 else 0.15,
        "grlpr_step": "each" if base.grlpr_step != "each" else "split"}))
    return OTHER


def _session(office: WorldView, **options: Any) -> Session:
    session = Session("s", office, seed=2, **options)
    session.start()
    return session


# --- settings and serve --reading -----------------------------------------------------


@pytest.mark.parametrize("name", reading_names())
def test_the_settings_take_every_reading(name: str) -> None:
    assert WebSettings(reading=name).reading == name


def test_the_settings_default_to_the_default_reading_and_refuse_others() -> None:
    assert WebSettings().reading == DEFAULT_READING
    with pytest.raises(ValidationError, match="unknown reading 'nope': expected one of") as error:
        WebSettings(reading="nope")
    assert all(name in str(error.value) for name in READINGS)


def test_serve_lists_reading_in_its_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["serve", "--help"])
    out = capsys.readouterr().out
    assert "--reading NAME" in out
    assert all(name in out.replace("-\n", "-").replace(" ", "") for name in READINGS)


def test_serve_refuses_an_unknown_reading_in_one_line(capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["serve", "--no-browser", "--reading", "nope"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and "Traceback" not in err
    assert "--reading: invalid choice: 'nope'" in err


@pytest.mark.parametrize("given", [None, "other"])
def test_serve_passes_the_reading_to_the_app(given: str | None, other: str,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    import app.web

    seen: list[WebSettings] = []

    def fake_create_app(settings: WebSettings) -> Any:
        seen.append(settings)
        raise ValueError("stop here")

    monkeypatch.setattr(app.web, "create_app", fake_create_app)
    argv = ["serve", "--no-browser", "--port", "0"]
    if given:
        argv += ["--reading", other]
    assert main(argv) == 2  # the fake's error, as a one-line message
    assert seen[0].reading == (other if given else DEFAULT_READING)


# --- a session under its reading --------------------------------------------------------


@pytest.mark.parametrize("name", [*reading_names(), OTHER])
def test_a_session_simulates_sees_and_learns_under_its_reading(
        name: str, other: str, office: WorldView) -> None:
    reading = get_reading(name)
    session = _session(office, reading=name, config=SimConfig(rho=4, sigma=0.8))
    try:
        state = session.send(Step(20)).result(TIMEOUT)
        assert state.reading == name and state.reading_note == ""
        assert state.sim == reading.sim(rho=4, sigma=0.8)
        assert state.learn == reading.learn()
        assert state.near_depth == reading.near_depth
        depth = session.call(lambda learner: learner.agent.repr.near_depth).result(TIMEOUT)
        assert depth == reading.near_depth
    finally:
        session.close()


def test_an_unknown_reading_is_refused(office: WorldView) -> None:
    with pytest.raises(ValueError, match="unknown reading 'nope'"):
        Session("s", office, reading="nope")
    session = _session(office)
    try:
        with pytest.raises(ValueError, match="unknown reading 'nope'"):
            session.send(SetReading("nope")).result(TIMEOUT)
        assert session.send(Step()).result(TIMEOUT).reading == DEFAULT_READING  # still runs
    finally:
        session.close()


def test_switching_the_reading_restarts_learning_and_keeps_the_rest(
        other: str, office: WorldView) -> None:
    changes: list[str] = []
    session = _session(office, on_reading_change=changes.append)
    try:
        session.send(SetConfig(SimConfig(rho=7, sigma=0.6, prolongation=0.05)))
        session.send(SetLearnConfig(LearnConfig(epsilon=0.3, alpha=0.1, grlpr=True)))
        session.send(SetVariant("split"))
        before = session.send(Step(300)).result(TIMEOUT)
        assert before.observations > 1
        session.send(SetLearning(False))
        after = session.send(SetReading(other)).result(TIMEOUT)
        reading = get_reading(other)
        assert (after.reading, after.near_depth) == (other, reading.near_depth)
        assert after.reading_note == f"reading changed to {other}: learning restarted"
        assert after.observations <= 1 and after.policy == f"new learner (reading {other})"
        assert after.sim == reading.sim(rho=7, sigma=0.6, prolongation=0.05)
        assert after.learn == reading.learn(epsilon=0.3, alpha=0.1, grlpr=True)
        assert (after.world, after.variant, after.learning) == ("office", "split", False)
        assert after.goals == after.collisions == 0
        assert changes == [other]
        depth = session.call(lambda learner: learner.agent.repr.near_depth).result(TIMEOUT)
        assert depth == reading.near_depth
        again = session.send(SetReading(other)).result(TIMEOUT)  # the same: nothing happens
        assert changes == [other] and again.policy == after.policy
        back = session.send(SetReading(DEFAULT_READING)).result(TIMEOUT)
        assert back.sim == get_reading(DEFAULT_READING).sim(rho=7, sigma=0.6, prolongation=0.05)
        assert changes == [other, DEFAULT_READING]
    finally:
        session.close()


def test_switching_keeps_the_robot_where_it_is(other: str, office: WorldView) -> None:
    session = _session(office)
    try:
        session.send(Step(5)).result(TIMEOUT)
        pose = session.state.pose
        assert session.send(SetReading(other)).result(TIMEOUT).pose == pose
    finally:
        session.close()


def test_a_new_config_keeps_the_fields_of_the_sessions_reading(
        other: str, office: WorldView) -> None:
    """The panel sends whole configs: their reading fields never outvote the session's."""
    session = _session(office, reading=other)
    try:
        foreign = get_reading(DEFAULT_READING).sim(rho=3)
        state = session.send(SetConfig(foreign)).result(TIMEOUT)
        assert state.sim == get_reading(other).sim(rho=3)
        state = session.send(SetLearnConfig(LearnConfig(grlpr_step="split", lam=0.5))
                             ).result(TIMEOUT)
        assert state.learn == get_reading(other).learn(lam=0.5)
    finally:
        session.close()


def test_sim_and_learn_under_a_reading_keep_what_it_leaves_open(other: str) -> None:
    reading = get_reading(other)
    mine = SimConfig(rho=2, sigma=0.5, prolongation=0.1, escape_actions=True, robot_radius=0.3)
    under = sim_under(reading, mine)
    assert under == reading.sim(rho=2, sigma=0.5, prolongation=0.1, escape_actions=True,
                                robot_radius=0.3)
    learn = learn_under(reading, LearnConfig(epsilon=0.2, grlpr=True))
    assert learn == reading.learn(epsilon=0.2, grlpr=True)


# --- policies trained under a reading ---------------------------------------------------


@pytest.fixture
def controlled(office: WorldView, tmp_path: Path) -> Iterator[tuple[Session, SessionController]]:
    session = _session(office)
    jobs = JobPool(1)
    try:
        yield session, SessionController(session, jobs, Storage(tmp_path), TrainingListener())
    finally:
        jobs.close()
        session.close()


def test_loading_a_policy_switches_to_the_reading_it_was_trained_under(
        other: str, controlled: tuple[Session, SessionController]) -> None:
    session, controller = controlled
    session.send(SetReading(other))
    rows = session.send(Step(300)).result(TIMEOUT).observations
    controller.save("deep")
    meta = controller.storage.policy_entry("deep").meta
    assert meta["reading"] == other and meta["near_depth"] == get_reading(other).near_depth
    session.send(SetReading(DEFAULT_READING)).result(TIMEOUT)
    label = controller.load("deep")
    assert label == f"policy deep (tabular), under reading {other} (the one it was trained under)"
    state = session.state
    assert state.reading == other and state.near_depth == get_reading(other).near_depth
    assert state.reading_note == (f"reading changed to {other}: policy deep (tabular) was "
                                  "trained under it")
    assert state.observations in (rows, rows + 1)  # the table was adopted, not reset
    assert controller.load("deep") == "policy deep (tabular)"  # the same reading: no switch


def test_a_policy_that_names_no_reading_drives_under_the_sessions(
        other: str, controlled: tuple[Session, SessionController]) -> None:
    session, controller = controlled
    session.send(Step(50)).result(TIMEOUT)
    controller.save("plain")
    path = controller.storage.find_policy("plain")
    from rlpr.policy import load_policy, save_policy

    policy = load_policy(path)
    meta = {k: v for k, v in policy.meta.items() if k != "reading"}
    save_policy(path, policy.table, meta)
    session.send(SetReading(other)).result(TIMEOUT)
    assert controller.load("plain") == (f"policy plain (tabular); it names no reading, so it "
                                        f"drives under {other}")
    assert session.state.reading == other


def test_an_adopted_table_of_another_reading_switches_the_session(
        other: str, office: WorldView) -> None:
    session = _session(office)
    try:
        sim = session.state.sim
        table = new_table(sim.num_rays + 1, sim.num_actions, 1 << 11)
        state = session.send(AdoptPolicy(table, "eq1", True, "trained +100 episodes",
                                         reading=other)).result(TIMEOUT)
        assert state.reading == other and state.learn.grlpr
        assert state.reading_note == (f"reading changed to {other}: trained +100 episodes was "
                                      "trained under it")
        kept = session.send(AdoptPolicy(table, "eq1", False, "no reading")).result(TIMEOUT)
        assert kept.reading == other  # None: the session's own
    finally:
        session.close()


@pytest.mark.parametrize("name", demo_policy_names())
def test_every_demo_policy_names_a_known_reading(name: str) -> None:
    reading = demo_policy_reading(name)
    assert reading in READINGS
    entry_meta = load_any_policy_with_meta(DEMOS_DIR / f"{name}.npz")[1]
    assert policy_reading(entry_meta) == reading


def test_a_demo_switches_to_its_policys_reading(other: str,
                                                controlled: tuple[Session, SessionController]
                                                ) -> None:
    session, controller = controlled

    class Panel:
        def reflect_noise(self, sim: SimConfig) -> None: ...
        def reflect_speed(self, speed: float | None) -> None: ...
        def reflect_views(self, views: object) -> None: ...
        def reflect_explore(self, *args: object) -> None: ...

    class NoCompanion:
        def set_policy(self, name: str | None) -> None: ...

    stage = Stage(controller, Panel(), NoCompanion())  # type: ignore[arg-type]
    session.send(SetReading(other)).result(TIMEOUT)
    policy = demo_policy_names()[0]
    state = stage.apply(Setup(world="office", noise=Noise(rho=3), policy=policy,
                              learning=False), "demo: test")
    wanted = demo_policy_reading(policy)
    assert wanted is not None and wanted != other
    assert state.reading == wanted and state.sim.rho == 3
    assert state.sim == get_reading(wanted).sim(rho=3)
    assert state.policy == f"{policy} (demo: test)"
    fresh = stage.apply(Setup(policy="new"), "lesson: test")  # a new learner keeps it
    assert fresh.reading == wanted


@pytest.mark.parametrize("own_reading", [True, False])
def test_the_companion_drives_under_its_policys_reading(own_reading: bool, other: str,
                                                        office: WorldView) -> None:
    import numpy as np
    import viser

    from app.web.session.session_state import Frame
    from app.web.teaching.companion import Companion
    from app.web.teaching.stage import demo_policy

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    session = _session(office, reading=other, config=SimConfig(rho=5))
    try:
        companion = Companion(server.scene, demo_policy, server.gui.add_markdown(""),
                              readings=demo_policy_reading if own_reading else None)
        name = demo_policy_names()[0]
        companion.set_policy(name)
        state = session.send(Step(3)).result(TIMEOUT)
        companion.show(Frame(state=state, trail=np.zeros((0, 2)), world=office))
        agent = companion._agent
        assert agent is not None
        wanted = demo_policy_reading(name) if own_reading else other
        assert wanted is not None
        reading = get_reading(wanted)
        assert agent.repr.near_depth == reading.near_depth
        assert agent.sim.config == reading.sim(rho=5)  # the session's noise
        assert agent.learn.grlpr_step == reading.grlpr_step
        companion.remove()
    finally:
        session.close()
        server.stop()


def test_the_learner_snapshot_records_the_reading(other: str, office: WorldView) -> None:
    session = _session(office, reading=other)
    try:
        snapshot = session.call(Learner.snapshot).result(TIMEOUT)
        assert snapshot.reading == other
        assert snapshot.near_depth == get_reading(other).near_depth
        assert snapshot.learn.grlpr_step == get_reading(other).grlpr_step
    finally:
        session.close()


# --- the hub and the REST API -----------------------------------------------------------


@pytest.fixture
def shared(other: str) -> Iterator[TestClient]:
    settings = WebSettings(port=0, shared=True, presenter_token=TOKEN, max_jobs=1,
                           reading=other)
    with TestClient(create_app(settings)) as client:
        yield client


def _command(client: TestClient, body: dict[str, Any]) -> Any:
    return client.post("/api/sessions/shared/commands", json=body,
                       headers={"X-Presenter-Token": TOKEN})


def test_rest_reports_and_switches_the_reading(other: str, shared: TestClient) -> None:
    health = shared.get("/api/health").json()
    assert health["reading"] == other and health["readings"] == list(READINGS)
    state = shared.get("/api/sessions/shared").json()
    assert state["reading"] == other  # serve --reading: the sessions start under it
    assert state["near_depth"] == get_reading(other).near_depth
    switched = _command(shared, {"command": "reading", "reading": DEFAULT_READING})
    assert switched.status_code == 200
    body = switched.json()
    assert body["reading"] == DEFAULT_READING
    assert body["reading_note"] == f"reading changed to {DEFAULT_READING}: learning restarted"
    assert body["sim"] == get_reading(DEFAULT_READING).sim().model_dump(mode="json")
    assert shared.get("/api/sessions/shared").json()["reading"] == DEFAULT_READING


def test_rest_refuses_a_bad_reading_clearly(shared: TestClient) -> None:
    bad = _command(shared, {"command": "reading", "reading": "nope"})
    assert bad.status_code == 422
    text = str(bad.json())
    assert "unknown reading 'nope': expected one of" in text
    assert all(name in text for name in READINGS)
    missing = _command(shared, {"command": "reading"})
    assert missing.status_code == 422 and "needs 'reading'" in str(missing.json())
    assert _command(shared, {"command": "reading", "reading": 5}).status_code == 422


def test_a_reading_change_cancels_the_sessions_background_training(
        other: str, shared: TestClient) -> None:
    context = shared.app.state.context  # type: ignore[attr-defined]
    controller = context.hub.controller("shared")
    job = controller.train(20_000)
    deadline = time.monotonic() + 30
    while job.info().status == "queued" and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _command(shared, {"command": "reading", "reading": DEFAULT_READING}
                    ).status_code == 200
    while not job.done() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert job.info().status == "cancelled"
    assert shared.get("/api/sessions/shared").json()["reading"] == DEFAULT_READING
