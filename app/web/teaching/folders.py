"""The panel's "Demos" and "Lessons" folders, the live learner's curve and the companion
robot, for one steering panel (a tab, or the presenter in shared mode).

A demo button applies its :class:`~app.web.session.setup.Setup` (``app.web.teaching.stage``); a
lesson button starts the lesson at its first step, "Next step" / "Previous step" move through it,
each step applying its own setup. The landing page's menus press these same buttons
(``static/teach.js``).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import viser

from app.errors import first_line
from app.web.panel.actions import ActionPanel
from app.web.panel.controller import SessionController
from app.web.panel.controls import ControlPanel
from app.web.panel.view import SessionView
from app.web.session.livecurve import LiveCurve
from app.web.session.session_state import SessionState
from app.web.session.setup import NEW_LEARNER, Setup, Views
from app.web.session.world_view import WorldView
from app.web.teaching.companion import Companion
from app.web.teaching.demos import DEMOS, Demo, quoted
from app.web.teaching.explore import ExplorePanel
from app.web.teaching.lessons import LESSONS_DIR, Lesson, LessonStep, load_lessons
from app.web.teaching.link_panel import LinkPanel
from app.web.teaching.question import QuestionView
from app.web.teaching.record_panel import Download, RecordPanel
from app.web.teaching.stage import Stage, demo_policy, demo_policy_names, demo_policy_reading
from sim.config import SimConfig

log = logging.getLogger(__name__)


DEMOS_INTRO = "One click sets world, noise, policy, views and speed, and plays."
LESSONS_INTRO = "Short guided lessons on the paper, a few steps each: pick one."


def lesson_label(number: int, lesson: Lesson) -> str:
    return f"{number} · {lesson.title}"


def step_markdown(lesson: Lesson, index: int) -> str:
    step = lesson.steps[index]
    return (f"**{lesson.title}** · step {index + 1} of {len(lesson.steps)} · *{step.paper}*\n\n"
            f"**{step.title}.** {step.text}\n\n**Try:** {step.ask}")


@dataclass
class _Running:
    name: str
    lesson: Lesson
    index: int = 0

    @property
    def step(self) -> LessonStep:
        return self.lesson.steps[self.index]


class TeachingPanel:
    """Demos, lessons, the live curve and the companion of one panel."""

    def __init__(self, gui: viser.GuiApi, scene: viser.SceneApi, view: SessionView,
                 controller: SessionController, controls: ControlPanel, actions: ActionPanel,
                 explore: ExplorePanel, *, lesson_dirs: tuple[Path, ...] | None = None,
                 download: Download | None = None) -> None:
        """``download(name, data)``: send a file to the tab's browser (the recording)."""
        self._controls, self._actions, self._explore = controls, actions, explore
        self._view, self._gui = view, gui
        self._lock = threading.Lock()
        self._running: _Running | None = None
        self.question: QuestionView | None = None
        folders = lesson_dirs or (LESSONS_DIR, controller.storage.root / "lessons")
        self.lessons, problems = load_lessons(folders, controller.world_names(),
                                              demo_policy_names())
        self._demos_folder = gui.add_folder("Demos", order=-0.5)
        with self._demos_folder:
            self.demo_text = gui.add_markdown(DEMOS_INTRO)
            self.demo_buttons = [self._demo_button(gui, d) for d in DEMOS]
            self.two_robots = gui.add_markdown("")
        self._lessons_folder = gui.add_folder("Lessons", order=-0.6)  # a step's text on top
        with self._lessons_folder:
            self.step_text = gui.add_markdown(LESSONS_INTRO)
            self.previous = gui.add_button("Previous step", icon=viser.Icon.ARROW_LEFT,
                                           visible=False)
            self.next = gui.add_button("Next step", icon=viser.Icon.ARROW_RIGHT, visible=False)
            self.lesson_buttons = [self._lesson_button(gui, k + 1, name, lesson)
                                   for k, (name, lesson) in enumerate(self.lessons.items())]
            self.problems = gui.add_markdown(
                "" if not problems else "**Lessons not loaded:**  \n" + "  \n".join(problems))
        self.previous.on_click(lambda event: self._move(-1, event))
        self.next.on_click(lambda event: self._move(+1, event))
        self.curve = LiveCurve(gui, switch=view.info.reference)  # one checkbox for both
        self.companion = Companion(scene, demo_policy, self.two_robots,
                                   readings=demo_policy_reading)
        self.stage = Stage(controller, self, self.companion)
        self.link = LinkPanel(gui, self, order=-0.4)
        self.recording = RecordPanel(gui, view, download, order=-0.35)
        view.frame_followers += [self.curve.show, self.companion.show]

    # --- demos ----------------------------------------------------------------------------
    def _demo_button(self, gui: viser.GuiApi, demo: Demo) -> viser.GuiButtonHandle:
        button = gui.add_button(demo.label, icon=viser.Icon.PLAYER_PLAY)
        button.on_click(lambda event: self._start_demo(demo, event))
        return button

    def _start_demo(self, demo: Demo, event: object = None) -> None:
        if not _by_person(event):
            return
        self._stop_lesson()
        self.demo_text.content = f"**{demo.label}** · {demo.text} {quoted(demo)}".strip()
        setup = _paper_unless_named(demo.setup)
        self._apply(lambda: self.stage.apply(setup, f"demo: {demo.label}"), self.demo_text)

    def start_demo(self, slug: str) -> None:
        """Start demo ``slug`` as its button would (tests, the REST API)."""
        for demo in DEMOS:
            if demo.slug == slug:
                self._start_demo(demo)
                return
        raise ValueError(f"no demo {slug!r}")

    # --- lessons --------------------------------------------------------------------------
    def _lesson_button(self, gui: viser.GuiApi, number: int, name: str,
                       lesson: Lesson) -> viser.GuiButtonHandle:
        button = gui.add_button(lesson_label(number, lesson), icon=viser.Icon.SCHOOL,
                                hint=lesson.summary)
        button.on_click(lambda event: self.start_lesson(name) if _by_person(event) else None)
        return button

    def start_lesson(self, name: str, step: int = 0) -> None:
        """Start lesson ``name`` at step ``step`` (from 0), setting that step's scene up."""
        lesson = self.lessons.get(name)
        if lesson is None:
            raise ValueError(f"no lesson {name!r} (lessons: {', '.join(self.lessons)})")
        if not 0 <= step < len(lesson.steps):
            raise ValueError(f"lesson {name!r} has steps 1 to {len(lesson.steps)}")
        with self._lock:
            self._running = _Running(name, lesson, step)
        self.demo_text.content = DEMOS_INTRO
        self._show_step()

    @property
    def running(self) -> tuple[str, int] | None:
        """(lesson name, step index) of the lesson running now."""
        with self._lock:
            return None if self._running is None else (self._running.name,
                                                       self._running.index)

    def move(self, delta: int) -> None:
        """Go ``delta`` steps on (Next: +1, Previous: -1); past the last step the lesson
        ends."""
        with self._lock:
            running = self._running
            if running is None:
                return
            index = running.index + delta
            if index >= len(running.lesson.steps):
                self._running = None
            else:
                running.index = max(index, 0)
        if self._running is None:
            self._clear_question()
            self.step_text.content = (f"**{running.lesson.title}**: done. Pick another lesson, "
                                      "or explore on your own.")
            self.previous.visible = self.next.visible = False
            return
        self._show_step()

    def _move(self, delta: int, event: object) -> None:
        if _by_person(event):
            self.move(delta)

    def _show_step(self) -> None:
        with self._lock:
            running = self._running
        if running is None:
            return
        self.step_text.content = step_markdown(running.lesson, running.index)
        self.previous.visible = running.index > 0
        self.next.visible = True
        last = running.index == len(running.lesson.steps) - 1
        self.next.label = "Finish lesson" if last else "Next step"
        scene = running.step.scene
        if scene.explain_bit is None:  # a step shows only the bit it names
            scene = scene.model_copy(update={"explain_bit": "off"})
        if running.index == 0:
            scene = _paper_unless_named(scene)
        self._clear_question()
        index = running.index

        def apply() -> None:
            state = self.stage.apply(scene, f"lesson: {running.lesson.title}")
            self._ask(running, index, state.variant, state.sim.num_actions)

        self._apply(apply, self.step_text)

    def _ask(self, running: _Running, index: int, variant: str, num_actions: int) -> None:
        """Step ``index``'s question, under its text (in the variant and with the actions
        its scene has now set up)."""
        question = running.lesson.steps[index].question
        if question is None:
            return
        with self._lock:
            if self._running is not running or running.index != index or self.question:
                return  # moved on meanwhile
            with self._lessons_folder:
                base, after = self.step_text.order, self.previous.order
                self.question = QuestionView(self._gui, question, variant,  # type: ignore[arg-type]
                                             num_actions, base + (after - base) / 10,
                                             step=(after - base) / 10)

    def _clear_question(self) -> None:
        with self._lock:
            question, self.question = self.question, None
        if question is not None:
            question.remove()

    def _stop_lesson(self) -> None:
        with self._lock:
            stopped, self._running = self._running is not None, None
        if stopped:
            self._clear_question()
            self.step_text.content = LESSONS_INTRO
            self.previous.visible = self.next.visible = False

    # --- what the tab shows, for a link -------------------------------------------------
    def views(self) -> Views:
        return self._actions.views()

    def explain_bit(self) -> int | str:
        selection = self._explore.selection
        return selection[1] if selection is not None and selection[0] == "bit" else "off"

    def shown_policy(self, state: SessionState) -> str | None:
        """The demo policy (or "new") the session's table came from; None: a table of this
        tab's own (trained here, loaded from a file, transferred)."""
        adopted = self.stage.adopted
        if adopted is not None and state.policy == adopted[1]:
            return adopted[0]
        return NEW_LEARNER if state.policy.startswith("new learner") else None

    def view_world(self) -> WorldView:
        return self._view.world.world

    # --- applying and following -----------------------------------------------------------
    def _apply(self, apply: Callable[[], object], message: viser.GuiMarkdownHandle) -> None:
        try:
            apply()
        except Exception as error:  # shown to the person, never a traceback
            log.info("setup not applied: %s", error)
            message.content += f"\n\n**Not set up:** {first_line(error)}"

    def reflect_noise(self, sim: SimConfig) -> None:
        self._controls.reflect_noise(sim)

    def reflect_speed(self, speed: float | None) -> None:
        self._controls.reflect_speed(speed)

    def reflect_views(self, views: Views) -> None:
        self._actions.reflect_views(views)

    def reflect_explore(self, explain_bit: int | str | None, freeze: bool | None,
                        hand_learning: bool | None) -> None:
        self._explore.reflect_explore(explain_bit, freeze, hand_learning)

    def remove(self) -> None:
        for follow in (self.curve.show, self.companion.show):
            if follow in self._view.frame_followers:
                self._view.frame_followers.remove(follow)
        self.companion.remove()
        self.curve.remove()
        self.link.remove()
        self.recording.remove()
        self._demos_folder.remove()
        self._lessons_folder.remove()


def _paper_unless_named(setup: Setup) -> Setup:
    """A demo, and a lesson's first step, start from the paper's tau' unless they name the
    what-if: a switch left on in an earlier lesson must not change what they show."""
    return setup if setup.tau_prime else setup.model_copy(update={"tau_prime": "piece"})


def _by_person(event: object) -> bool:
    """A click from a browser (viser also calls back for values the server sets), or a
    direct call (``event`` None)."""
    return event is None or getattr(event, "client_id", None) is not None
