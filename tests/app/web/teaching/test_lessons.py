"""Lessons are data: every shipped lesson file loads, a broken one gets a message naming the
file and the field, and what each step promises (bits, lit regions) holds once the step is
set up on a real session (app.web.teaching.stage). The browser test checks the same on screen."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from app.storage import Storage
from app.web.panel.controller import SessionController, TrainingListener
from app.web.scene.overlays import lit_regions
from app.web.session.job_pool import JobPool
from app.web.session.learner import Learner
from app.web.session.session import Session
from app.web.session.setup import Setup, Views
from app.web.session.world_view import all_world_names, load_world_view
from app.web.teaching.lessons import (
    LESSONS_DIR,
    Lesson,
    LessonError,
    lesson_files,
    load_lessons,
    parse_lesson,
)
from app.web.teaching.stage import Stage, demo_policy_names
from sim.config import SimConfig

TIMEOUT = 30.0


def shipped() -> dict[str, Lesson]:
    lessons, problems = load_lessons([LESSONS_DIR], all_world_names(Storage(Path("/nonexistent"))),
                                     demo_policy_names())
    assert problems == []
    return lessons


def test_at_least_five_shipped_lessons_load_and_name_the_paper() -> None:
    lessons = shipped()
    assert len(lessons) >= 5
    assert len(lessons) == len(lesson_files([LESSONS_DIR]))
    assert [lesson.order for lesson in lessons.values()] == sorted(
        lesson.order for lesson in lessons.values())
    for lesson in lessons.values():
        assert 3 <= len(lesson.steps) <= 8
        for step in lesson.steps:
            assert any(word in step.paper for word in ("Section", "Eq.", "Fig."))


@pytest.mark.parametrize(("text", "message"), [
    (b'title = "x"\nsummary = "y"\n', "steps: Field required"),
    (b'title = "x"\nsummary = "y"\n[[steps]]\ntitle = "a"\npaper = "Eq. 1"\ntext = "t"\n'
     b'ask = "q"\n[steps.scene]\npose = [1, 2]\n', "steps[0].scene.pose"),
    (b'title = "x"\nsummary = "y"\n[[steps]]\ntitle = "a"\npaper = "Eq. 1"\ntext = "t"\n'
     b'ask = "q"\nrubbish = 1\n', "steps[0].rubbish: Extra inputs are not permitted"),
    (b'title = "x"\nsummary = "y"\n[[steps]]\ntitle = "a"\npaper = "Eq. 1"\ntext = "t"\n'
     b'ask = "q"\n[steps.expect]\nlit = ["R99"]\n', "steps[0].expect: lit: expected region"),
    (b'title = "x"\nsummary = "y"\n[[steps]]\ntitle = "a"\npaper = "Eq. 1"\ntext = "t"\n'
     b'ask = "q"\n[steps.scene]\nplay = true\n[steps.expect]\nlit = ["R9"]\n',
     "must not play"),
    (b'title = "x\n', "not valid TOML"),
    (b"\xff\xfe", "expected UTF-8"),
])
def test_a_broken_lesson_says_which_field_is_wrong(text: bytes, message: str) -> None:
    with pytest.raises(LessonError) as error:
        parse_lesson(text, "mine.toml")
    assert any(line.startswith("mine.toml: ") and message in line
               for line in error.value.problems), error.value.problems


def test_unknown_worlds_and_policies_are_named(tmp_path: Path) -> None:
    (tmp_path / "bad.toml").write_text(
        'title = "x"\nsummary = "y"\n[[steps]]\ntitle = "a"\npaper = "Eq. 1"\ntext = "t"\n'
        'ask = "q"\n[steps.scene]\nworld = "atlantis"\npolicy = "best"\n')
    (tmp_path / "good.toml").write_bytes((LESSONS_DIR / "1-regions.toml").read_bytes())
    lessons, problems = load_lessons([tmp_path], ["office"], ["office-grlpr"])
    assert list(lessons) == ["good"]
    assert any("bad.toml: steps[0].scene.world" in p and "'atlantis'" in p for p in problems)
    assert any("bad.toml: steps[0].scene.policy" in p and "'best'" in p for p in problems)


class _Panel:
    """Records what a setup asks the panel's widgets to show."""

    def __init__(self) -> None:
        self.views: Views | None = None
        self.explain: int | str | None = None

    def reflect_noise(self, sim: SimConfig) -> None: ...
    def reflect_speed(self, speed: float | None) -> None: ...

    def reflect_views(self, views: Views) -> None:
        self.views = views

    def reflect_explore(self, explain_bit: int | str | None, freeze: bool | None,
                        hand_learning: bool | None) -> None:
        if explain_bit is not None:
            self.explain = explain_bit


class _NoCompanion:
    def set_policy(self, name: str | None) -> None: ...


@pytest.fixture
def stage(tmp_path: Path) -> Iterator[Stage]:
    session = Session("lessons", load_world_view("office"), seed=1)
    session.start()
    jobs = JobPool(1)
    controller = SessionController(session, jobs, Storage(tmp_path), TrainingListener())
    try:
        yield Stage(controller, _Panel(), _NoCompanion())
    finally:
        jobs.close()
        session.close()


def psi_r(session: Session) -> int:
    return int(session.call(Learner.current_rlpr).result(TIMEOUT))


@pytest.mark.parametrize("name", sorted(shipped()))
def test_every_step_shows_what_it_promises(stage: Stage, name: str) -> None:
    lesson = shipped()[name]
    session = stage.controller.session
    for k, step in enumerate(lesson.steps):
        scene = step.scene.model_copy(update={"background_training": None, "play": False})
        state = stage.apply(scene, f"lesson {name}")
        if step.scene.world is not None:
            assert state.world == step.scene.world
        if step.scene.pose is not None:
            assert state.pose[:2] == pytest.approx(step.scene.pose[:2])
        code = psi_r(session)
        lit, _ = lit_regions(state.variant, code)  # type: ignore[arg-type]
        expect = step.expect
        where = f"{name} step {k + 1}: psi_r = {code}, lit {sorted(lit)}"
        assert set(expect.lit) <= lit, where
        assert not set(expect.dark) & lit, where
        assert all(code >> b & 1 for b in expect.bits_on), where
        assert not any(code >> b & 1 for b in expect.bits_off), where


def test_a_setup_with_an_unknown_policy_sends_nothing(stage: Stage) -> None:
    before = stage.controller.session.state
    with pytest.raises(ValueError, match="no demo policy 'best'"):
        stage.apply(Setup(world="floor", policy="best"), "test")
    after = stage.controller.session.state
    assert (after.world, after.policy) == (before.world, before.policy)


def test_lesson_check_names_each_problem(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    from app.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text('title = "x"\nsummary = "y"\n[[steps]]\ntitle = "a"\npaper = "Eq. 1"\n'
                   'text = "t"\nask = "q"\n[steps.scene]\npose = [1, 2]\n')
    assert main(["lesson", "check", str(LESSONS_DIR / "1-regions.toml"), str(bad),
                 "--data-dir", str(tmp_path)]) == 2
    out = capsys.readouterr().out.splitlines()
    assert out[0].endswith("1-regions.toml: ok, 'Regions and the bits of psi_r', 5 steps")
    assert out[1:] == [f"{bad}: steps[0].scene.pose[2]: Field required"]


def test_lesson_check_loads_the_worlds_and_places_the_poses(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """It said 'ok' for a lesson naming a broken user world, and for a pose on a wall or
    500 m off the world: the class found out in the panel."""
    from app.cli import main

    (tmp_path / "worlds").mkdir()
    (tmp_path / "worlds" / "broken.json").write_text('{"schema_version": 1, "name": "broken"}')
    step = 'title = "a"\npaper = "Eq. 1"\ntext = "t"\nask = "q"\n'
    files = {}
    for name, scene in (("bad-world", 'world = "broken"'),
                        ("far", 'world = "office"\npose = [500, -300, 0]'),
                        ("on-wall", 'world = "office"\npose = [7, 0.1, 0]'),
                        ("later", 'world = "office"\n[[steps]]\n' + step
                         + '[steps.scene]\npose = [7, 0.1, 90]')):
        files[name] = tmp_path / f"{name}.toml"
        files[name].write_text(f'title = "x"\nsummary = "y"\n[[steps]]\n{step}'
                               f'[steps.scene]\n{scene}\n')
    assert main(["lesson", "check", *map(str, files.values()), "--data-dir",
                 str(tmp_path)]) == 2
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"{files['bad-world']}: steps[0].scene.world: 'broken' does not "
                             "load: ")
    for line, name, k in zip(out[1:], ("far", "on-wall", "later"), (0, 0, 1), strict=True):
        assert line.startswith(f"{files[name]}: steps[{k}].scene.pose: expected a place in "
                               "'office' where the robot (0.25 m) fits"), line


def test_lesson_list_shows_the_panel_s_lessons(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    from app.cli import main

    (tmp_path / "lessons").mkdir()
    (tmp_path / "lessons" / "mine.toml").write_text(
        'title = "Mine"\norder = 9\nsummary = "s"\n[[steps]]\ntitle = "a"\npaper = "Eq. 1"\n'
        'text = "t"\nask = "q"\n')
    assert main(["lesson", "list", "--data-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "1-regions: 1 · Regions and the bits of psi_r (5 steps)"
    assert "mine: 6 · Mine (1 steps)" in out
