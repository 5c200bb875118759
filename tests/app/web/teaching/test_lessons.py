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
    assert out[0].endswith("1-regions.toml: ok, 'Regions and the bits of psi_r', 5 steps, 5 "
                           "of them promising what is on screen, each computed; 1 question, "
                           "1 answer computed")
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


_PROMISING = """title = "x"
summary = "y"
[[steps]]
title = "a"
paper = "Eq. 1"
text = "t"
ask = "q"
[steps.scene]
world = "office"
noise = {}
policy = "new"
variant = "eq1"
pose = [3.0, 5.0, 0.0]
explain_bit = 1
[steps.expect]
%s
"""


def test_lesson_check_computes_what_a_step_promises(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """It said 'ok' to a step whose expect is false for its pose: the page then showed
    something else than the text promised. lessons/1-regions.toml's first step, in the
    middle of the corridor heading east: R1, R2, R3, R5, R6, R7 lit, bits 0, 1, 4, 5."""
    from app.cli import main

    files = {name: tmp_path / f"{name}.toml" for name in ("true", "false", "noisy", "moved")}
    files["true"].write_text(_PROMISING % 'lit = ["R2", "R6"]\ndark = ["R4", "R9"]\n'
                             'bits_on = [0, 1]\nbits_off = [2, 6]\noutlined = ["R3", "R2"]')
    files["false"].write_text(_PROMISING % 'lit = ["R4"]\ndark = ["R2"]\nbits_on = [6]\n'
                              'bits_off = [1]\noutlined = ["R9"]')
    files["noisy"].write_text((_PROMISING % "bits_on = [1]").replace("noise = {}",
                                                                     "noise = { rho = 10 }"))
    files["moved"].write_text((_PROMISING % "bits_on = [1]").replace(
        "[steps.expect]", "play = true\n[[steps]]\ntitle = 'b'\npaper = 'p'\ntext = 't'\n"
        "ask = 'q'\n[steps.expect]"))
    assert main(["lesson", "check", str(files["true"]), "--data-dir", str(tmp_path)]) == 0
    assert capsys.readouterr().out.endswith("1 of them promising what is on screen, each "
                                            "computed; 0 questions, 0 answers computed\n")
    assert main(["lesson", "check", *map(str, list(files.values())[1:]), "--data-dir",
                 str(tmp_path)]) == 2
    out = capsys.readouterr().out.splitlines()
    at = ("at (3, 5, 0 deg) psi_r has bits [0, 1, 4, 5], lights "
          "['R1', 'R2', 'R3', 'R5', 'R6', 'R7']")
    where = f"{files['false']}: steps[0].expect"
    assert out[:5] == [  # every problem of the file at once
        f"{where}.lit: ['R4'] do not hold: {at}",
        f"{where}.dark: ['R2'] do not hold: {at}",
        f"{where}.bits_on: [6] do not hold: {at}",
        f"{where}.bits_off: [1] do not hold: {at}",
        f"{where}.outlined: ['R9'] are not outlined: 'Explain bit' shows bit 1, which "
        "outlines ['R3', 'R2']"]
    assert out[5].startswith(f"{files['noisy']}: steps[0].expect: promised under line noise "
                             "rho = 10")
    assert out[6].startswith(f"{files['moved']}: steps[1].expect: cannot be checked: the pose "
                             "here is whatever the tab had")
    assert len(out) == 7


def test_lesson_check_reports_names_and_poses_together(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from app.cli import main

    path = tmp_path / "two.toml"
    path.write_text((_PROMISING % "bits_on = [1]").replace('policy = "new"',
                                                           'policy = "no-such-policy"')
                    .replace("pose = [3.0, 5.0, 0.0]", "pose = [500.0, 5.0, 0.0]"))
    assert main(["lesson", "check", str(path), "--data-dir", str(tmp_path)]) == 2
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"{path}: steps[0].scene.policy: expected 'new' or a demo policy")
    assert out[1].startswith(f"{path}: steps[0].scene.pose: expected a place in 'office'")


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
    assert f"mine: {len(out)} · Mine (1 steps)" in out  # order 9: after the shipped ones
