"""The panel's "Link to this scene": "Copy link" puts the link of what the tab shows into the
"Scene link" field; a link typed or pasted there (or the landing page's own address, which
``static/teach.js`` puts there when the page opens) sets that scene up in this tab.

The link's format and its checks are :mod:`app.web.teaching.links`; setting the scene up is
the stage's (as for a demo or a lesson step). A link is checked whole before anything
changes: a bad or stale one leaves the tab as it was and says why under the field.
"""

from __future__ import annotations

import logging
import threading
from typing import TYPE_CHECKING

import viser

from app.errors import first_line
from app.web.panel.controls import by_person, set_value
from app.web.session.inbox import SetReading
from app.web.session.setup import NEW_LEARNER
from app.web.teaching.links import LinkError, SceneLink, Shown, make_link, read_link
from app.web.teaching.stage import TIMEOUT, demo_policy_names
from rlpr.readings import reading_names
from sim.placement import free_space, placeable

if TYPE_CHECKING:
    from app.web.teaching.folders import TeachingPanel

log = logging.getLogger(__name__)

COPY = "Copy link"
FIELD = "Scene link"
HINT = ("The link of what this tab shows: world, reading, noise, policy, pose, views, lesson "
        "and step. Paste a link here and press Enter to open it in this tab.")


class LinkPanel:
    """"Copy link", the "Scene link" field and what happened to the last link."""

    def __init__(self, gui: viser.GuiApi, teaching: TeachingPanel, order: float) -> None:
        self._teaching = teaching
        self._lock = threading.Lock()  # one link at a time
        self.folder = gui.add_folder("Link to this scene", order=order, expand_by_default=True)
        with self.folder:
            self.copy = gui.add_button(COPY, icon=viser.Icon.LINK, hint=HINT)
            self.field = gui.add_text(FIELD, "", hint=HINT)
            self.status = gui.add_markdown("")
        self.copy.on_click(self._on_copy)
        self.field.on_update(by_person(self._on_field))

    def _on_copy(self, event: viser.GuiEvent) -> None:
        if event.client_id is not None:
            self.make()

    def _on_field(self) -> None:
        self.open(str(self.field.value))

    def make(self) -> str:
        """The link of what the tab shows now, put in the field (tests, the page)."""
        teaching = self._teaching
        state = teaching.stage.controller.session.state
        shown = Shown(teaching.views(), teaching.explain_bit(), teaching.shown_policy(state),
                      teaching.running)
        link, notes = make_link(state, shown, teaching.stage.controller.world_names())
        if shown.policy == NEW_LEARNER and state.observations:
            notes.append(f"this tab's learner has met {state.observations} observations: the "
                         "link opens a new, empty one")
        set_value(self.field, link)  # set by the server: by_person ignores its on_update
        self.status.content = ("Link of this scene (copy it from the field)."
                               + "".join(f"  \nNot in the link: {note}." for note in notes))
        return link

    def open(self, link: str) -> SceneLink | None:
        """Check ``link`` and set its scene up; None (and the problems shown) if it cannot."""
        if not link.strip():
            return None
        with self._lock:
            try:
                target = self._read(link)
                self._apply(target)
            except LinkError as error:
                self.status.content = "**Link not opened:**  \n" + "  \n".join(error.problems)
                return None
            except Exception as error:  # a world that no longer loads, a session closing
                log.info("link not applied: %s", error)
                self.status.content = f"**Link not opened:** {first_line(error)}"
                return None
        self.status.content = f"**Link opened:** {_describe(target)}"
        return target

    def _read(self, link: str) -> SceneLink:
        teaching, controller = self._teaching, self._teaching.stage.controller
        target = read_link(link, worlds=controller.world_names(), policies=demo_policy_names(),
                           readings=reading_names(),
                           lessons={name: len(lesson.steps)
                                    for name, lesson in teaching.lessons.items()})
        pose = target.setup.pose
        if pose is not None:
            lesson_world = (teaching.lessons[target.lesson].steps[target.step].scene.world
                            if target.lesson else None)
            name = target.setup.world or lesson_world
            world = (controller.open_world(name) if name else teaching.view_world())
            radius = controller.session.state.sim.robot_radius
            if not (placeable(world.arrays, radius, pose[0], pose[1])
                    and free_space(world.world, radius).contains(pose[0], pose[1])):
                raise LinkError([f"pose ({pose[0]:g}, {pose[1]:g}): not a place in "
                                 f"{world.name!r} where the robot fits (inside the building, "
                                 "clear of its walls)"])
        return target

    def _apply(self, target: SceneLink) -> None:
        teaching = self._teaching
        session = teaching.stage.controller.session
        if target.reading is not None and target.reading != session.state.reading:
            session.send(SetReading(target.reading)).result(TIMEOUT)
        if target.lesson is not None:
            teaching.start_lesson(target.lesson, target.step)
        if target.setup.model_dump(exclude_none=True):
            teaching.stage.apply(target.setup, "link")

    def remove(self) -> None:
        self.folder.remove()


def _describe(target: SceneLink) -> str:
    setup, parts = target.setup, []
    if target.lesson:
        parts.append(f"lesson {target.lesson}, step {target.step + 1}")
    if setup.world:
        parts.append(f"world {setup.world}")
    if target.reading:
        parts.append(f"reading {target.reading}")
    if setup.noise is not None:
        rho = "perfect lines" if setup.noise.rho is None else f"rho = {setup.noise.rho}"
        parts.append(f"{rho}, prolongation {setup.noise.prolongation:g} m, "
                     f"sigma {setup.noise.sigma:g}")
    if setup.tau_prime == "wall":
        parts.append("tau' by wall (a what-if, not the paper's)")
    if setup.policy:
        parts.append("a new learner" if setup.policy == NEW_LEARNER else
                     f"policy {setup.policy}")
    if setup.pose is not None:
        parts.append("pose ({:g}, {:g}, {:g} deg)".format(*setup.pose))
    return "; ".join(parts) or "nothing to change"
