"""Guided lessons: data files, one per lesson, in ``lessons/`` (shipped) and
``DATA_DIR/lessons`` (a teacher's own). Format: docs/lessons.md.

A lesson is a few steps; each names the paper's section or equation, sets the scene up (a
:class:`~app.web.session.setup.Setup`), says what to look at and asks one thing; it may also
ask a :class:`Question` the page checks (``app.web.teaching.question``). What a step
promises to be on screen (``expect``: regions lit, bits on or off, the explained bit's regions) is
checked by the browser test for every step of every lesson, so it must hold right after the
step is set up: such a step does not play.

:func:`load_lessons` reads the files; a broken one gives :class:`LessonError` with one line
per problem (file, field, what was expected, what was found), never a traceback.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from app.web.session.setup import Setup
from rlpr.regions import DESCRIPTIONS
from sim.config import ACTION_NAMES

LESSONS_DIR = Path(__file__).resolve().parents[3] / "lessons"
"""The shipped lessons (``lessons/*.toml``)."""
MAX_LESSON_BYTES = 256 * 1024
REGION_NAMES = frozenset(DESCRIPTIONS)
_NAME = re.compile(r"^[a-z0-9][a-z0-9_-]{0,63}$")


class Expect(BaseModel):
    """What a step promises is on screen once it is set up."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    lit: tuple[str, ...] = Field((), description="regions lit by psi_r")
    dark: tuple[str, ...] = Field((), description="regions not lit")
    bits_on: tuple[int, ...] = ()
    bits_off: tuple[int, ...] = ()
    outlined: tuple[str, ...] = Field((), description="regions 'Explain bit' outlines")

    @model_validator(mode="after")
    def _names(self) -> Expect:
        for field in ("lit", "dark", "outlined"):
            for name in getattr(self, field):
                if name not in REGION_NAMES:
                    raise ValueError(f"{field}: expected region names "
                                     f"({', '.join(sorted(REGION_NAMES))}), found {name!r}")
        for bit in (*self.bits_on, *self.bits_off):
            if not 0 <= bit <= 12:
                raise ValueError(f"bits: expected 0..12, found {bit}")
        return self

    @property
    def empty(self) -> bool:
        return not (self.lit or self.dark or self.bits_on or self.bits_off or self.outlined)


class Question(BaseModel):
    """A question the page checks: the bits of psi_r that are on, the greedy action, or one
    of a few choices. ``answer`` is the right one; ``explain`` says why, shown once the
    student has it right (or after two wrong tries, with the answer). ``rlpr-lab lesson
    check`` computes the bits and the greedy action at the step's pose and compares."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: Literal["bits", "action", "choice"] = Field(
        description="bits: pick the bits of psi_r that are on; action: pick the greedy "
        "action of the step's policy; choice: pick one of 'choices'")
    prompt: str = Field(min_length=1, max_length=300)
    choices: tuple[str, ...] = Field((), description="for kind = 'choice': 2 to 5 answers")
    answer: tuple[int, ...] | str = Field(
        description="bits: the bits on, e.g. [0, 1, 4, 5]; action: forward, left or right; "
        "choice: the right one of 'choices', word for word")
    explain: str = Field(min_length=1, max_length=600)

    @model_validator(mode="after")
    def _answer(self) -> Question:
        if self.kind == "bits":
            if not isinstance(self.answer, tuple) or len(set(self.answer)) != len(self.answer):
                raise ValueError(f"answer: expected the bits that are on, each once, e.g. "
                                 f"[0, 1, 4, 5], found {self.answer!r}")
            if not all(0 <= bit <= 12 for bit in self.answer):
                raise ValueError(f"answer: expected bits 0..12, found {list(self.answer)}")
        elif self.kind == "action":
            if self.answer not in ACTION_NAMES:
                raise ValueError(f"answer: expected an action ({', '.join(ACTION_NAMES)}), "
                                 f"found {self.answer!r}")
        else:
            if not 2 <= len(self.choices) <= 5 or len(set(self.choices)) != len(self.choices):
                raise ValueError(f"choices: expected 2 to 5 different answers, found "
                                 f"{len(self.choices)}")
            if self.answer not in self.choices:
                raise ValueError(f"answer: expected one of the choices "
                                 f"({', '.join(map(repr, self.choices))}), found {self.answer!r}")
        if self.kind != "choice" and self.choices:
            raise ValueError(f"choices: only for kind = 'choice', found them for {self.kind!r}")
        return self

    @property
    def bits(self) -> frozenset[int]:
        """The right bits (kind 'bits')."""
        return frozenset(self.answer) if isinstance(self.answer, tuple) else frozenset()


class LessonStep(BaseModel):
    """One step: the scene, one or two sentences, one thing to look at or try."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    title: str = Field(min_length=1, max_length=80)
    paper: str = Field(min_length=1, max_length=80, description="the paper's section / "
                       "equation, e.g. 'Section 3, Eq. (1)'")
    text: str = Field(min_length=1, max_length=600)
    ask: str = Field(min_length=1, max_length=300, description="the one thing to try")
    scene: Setup = Field(default_factory=Setup)
    expect: Expect = Field(default_factory=Expect)
    question: Question | None = None

    @model_validator(mode="after")
    def _still(self) -> LessonStep:
        if not self.expect.empty and self.scene.play:
            raise ValueError("expect: a step that promises what is on screen must not play "
                             "(scene.play = true moves the robot and changes it)")
        if self.question is not None and self.question.kind != "choice" and self.scene.play:
            raise ValueError(f"question: a {self.question.kind!r} question is about the "
                             "step's pose, so the step must not play (scene.play = true)")
        return self


class Lesson(BaseModel):
    """A lesson file."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    title: str = Field(min_length=1, max_length=80)
    order: int = Field(100, ge=0, le=10_000, description="lessons are listed by it")
    summary: str = Field(min_length=1, max_length=300)
    steps: tuple[LessonStep, ...] = Field(min_length=1, max_length=20)


class LessonError(ValueError):
    """A lesson file that cannot be used; ``problems`` has one line each."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        super().__init__(problems[0] if problems else "lesson error")


def _location(loc: tuple[int | str, ...]) -> str:
    text = ""
    for part in loc:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text or "(the file)"


def parse_lesson(data: bytes, source: str) -> Lesson:
    """A lesson from TOML bytes; :class:`LessonError` naming each problem otherwise."""
    if len(data) > MAX_LESSON_BYTES:
        raise LessonError([f"{source}: larger than {MAX_LESSON_BYTES // 1024} KiB"])
    try:
        tree = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as error:
        raise LessonError([f"{source}: expected UTF-8 text, found byte {error.start}"]) from None
    except tomllib.TOMLDecodeError as error:
        raise LessonError([f"{source}: not valid TOML ({error})"]) from None
    except RecursionError:  # arrays or tables nested thousands deep
        raise LessonError([f"{source}: not valid TOML for a lesson (nested too deep)"]) from None
    try:
        return Lesson.model_validate(tree)
    except ValidationError as error:
        problems = []
        items = error.errors()
        if any(len(i["loc"]) > 1 for i in items):  # broken steps also fail "at least 1 step"
            items = [i for i in items if i["type"] != "too_short" or len(i["loc"]) > 1]
        for item in items:
            found = item.get("input")
            shown = "" if isinstance(found, dict | list) else f", found {found!r}"[:80]
            message = str(item["msg"]).removeprefix("Value error, ")
            problems.append(f"{source}: {_location(item['loc'])}: {message}{shown}")
        raise LessonError(problems) from None


def check_references(lesson: Lesson, source: str, worlds: Iterable[str],
                     policies: Iterable[str]) -> list[str]:
    """Problems with what the lesson names: worlds, demo policies, companions."""
    worlds, policies = set(worlds), set(policies)
    problems = []
    for k, step in enumerate(lesson.steps):
        scene = step.scene
        where = f"{source}: steps[{k}].scene"
        if scene.world is not None and scene.world not in worlds:
            problems.append(f"{where}.world: expected one of {', '.join(sorted(worlds))}, "
                            f"found {scene.world!r}")
        if scene.policy not in (None, "new") and scene.policy not in policies:
            problems.append(f"{where}.policy: expected 'new' or a demo policy "
                            f"({', '.join(sorted(policies))}), found {scene.policy!r}")
        if scene.companion not in (None, "none") and scene.companion not in policies:
            problems.append(f"{where}.companion: expected 'none' or a demo policy, found "
                            f"{scene.companion!r}")
    return problems


def read_lesson(path: Path) -> tuple[Lesson, str]:
    """The lesson of a file and the name messages give it; :class:`LessonError` with every
    problem of its TOML and fields otherwise."""
    source = path.name if path.parent == LESSONS_DIR else str(path)
    try:
        with path.open("rb") as stream:  # at most one byte past the limit: /dev/zero ends
            data = stream.read(MAX_LESSON_BYTES + 1)
    except OSError as error:
        raise LessonError([f"{source}: cannot read it ({error.strerror})"]) from None
    return parse_lesson(data, source), source


def load_lesson(path: Path, worlds: Iterable[str], policies: Iterable[str]) -> Lesson:
    lesson, source = read_lesson(path)
    problems = check_references(lesson, source, worlds, policies)
    if problems:
        raise LessonError(problems)
    return lesson


def lesson_files(folders: Iterable[Path]) -> list[Path]:
    """``*.toml`` of each folder whose name is a lesson name (lower case, digits, - and _)."""
    files = []
    for folder in folders:
        if folder.is_dir():
            files += [p for p in sorted(folder.glob("*.toml")) if _NAME.match(p.stem)]
    return files


def load_lessons(folders: Iterable[Path], worlds: Iterable[str], policies: Iterable[str]
                 ) -> tuple[dict[str, Lesson], list[str]]:
    """The good lessons of ``folders`` by file name (a later folder's file of the same name
    wins), listed by ``order``, and one line per problem of the broken ones."""
    worlds, policies = list(worlds), list(policies)
    lessons: dict[str, Lesson] = {}
    problems: list[str] = []
    for path in lesson_files(folders):
        try:
            lessons[path.stem] = load_lesson(path, worlds, policies)
        except LessonError as error:
            problems += error.problems
    ordered = dict(sorted(lessons.items(), key=lambda item: (item[1].order, item[0])))
    return ordered, problems
