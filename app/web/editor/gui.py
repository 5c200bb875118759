"""The "Editor" folder of a tab's panel: its widgets, what each does, the status and problems.

:class:`EditorGui` is the panel side of :class:`~app.web.editor.mode.ClientEditor`: it builds
the folder (``client.gui``), turns a person's changes into operations on the edited world
(edit mode on and off, tools, snapping, landmark ids, a new world or a copy, saving) and writes
the status and problem lists (:func:`problems_markdown`).
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable, Coroutine
from typing import Any, cast

import viser

from app.api.deps import same_token
from app.storage import Storage
from app.storage_rules import StorageError
from app.web.editor.draft import Point
from app.web.editor.drawing import EditorScene
from app.web.editor.problems import EditorProblem
from app.web.editor.state import DEFAULT_SNAP, EditError, EditorState
from app.web.scene.nodes import set_visible_on
from app.web.scene.world_scene import LIVE_ROOT
from sim.loading import WorldError

EMPTY_WORLD = "empty world"
TOOLS = ("Wall", "Select", "Delete", "Goal", "Start")
TOOL_HINTS = {
    "Wall": "click points one after another: each click adds a wall from the last point "
            "(ends join wall ends nearby; *End line* stops)",
    "Select": "click a wall to select it and edit its landmark id",
    "Delete": "click a wall, the goal or a start region to delete it",
    "Goal": "click two opposite corners of the goal",
    "Start": "click two opposite corners of a start region",
}
_DRAG_HINT = "Drag walls, their ends, the goal or start regions to move them."
CAMERA_FOV = math.radians(30.0)


def problems_markdown(problems: list[EditorProblem]) -> str:
    if not problems:
        return "**No problems**: ready to save and train."
    lines = [f"**{len(problems)} problem{'s' * (len(problems) > 1)}** (red in the scene):"]
    lines += [f"- **{_escape(p.cause.label)}**: {_escape(str(p.problem))}" for p in problems]
    return "\n".join(lines)


def _escape(text: str) -> str:
    return "".join(f"\\{c}" if c in "\\`*_[]<>#|~" else c for c in text)


class EditorGui:
    """The panel of one tab's editor (a part of :class:`~app.web.editor.mode.ClientEditor`)."""

    # what it uses of the editor (set in ClientEditor.__init__, or its methods)
    client: viser.ClientHandle
    storage: Storage
    state: EditorState
    message: str
    _on_saved: Callable[[str], None] | None
    _write_token: str | None
    _read_only: bool
    _lock: threading.RLock
    _tool: str
    _pending: Point | None
    _confirm_replace: str | None
    _closed: bool
    _scene: EditorScene
    _apply: Callable[..., bool]
    _refresh: Callable[[], None]
    _on_ground_click: Callable[[viser.SceneClickEvent], Coroutine[Any, Any, None]]

    # --- panel -----------------------------------------------------------------------------

    def _build_panel(self, gui: viser.GuiApi) -> None:
        with gui.add_folder("Editor", order=20, expand_by_default=False):
            self.edit_mode = gui.add_checkbox(
                "Edit mode", False, hint="Draw, move and save your own world here")
            self._body = gui.add_folder("World editor")
            with self._body:
                self.tool = gui.add_button_group("Tool", TOOLS)
                self.tool_hint = gui.add_markdown("")
                self.end_line = gui.add_button("End line")
                self.snap = gui.add_checkbox("Snap to grid", True)
                self.snap_step = gui.add_number("Snap step (m)", DEFAULT_SNAP, min=0.05,
                                                max=5.0, step=0.05)
                self.selection = gui.add_markdown("")
                self.landmark = gui.add_number("Landmark id", 0, min=0, max=2**31 - 1, step=1)
                self.delete_wall = gui.add_button("Delete wall")
                self.undo = gui.add_button("Undo", icon=viser.Icon.ARROW_BACK_UP)
                self.redo = gui.add_button("Redo", icon=viser.Icon.ARROW_FORWARD_UP)
                self.begin_with = gui.add_dropdown("Begin with", self._world_options())
                self.new_world = gui.add_button("New world", hint="An empty world, or a copy "
                                                "of the world chosen above (undo goes back)")
                self.name = gui.add_text("Name", self.state.draft.name)
                self.description = gui.add_text("Description", "")
                self.landmarks = gui.add_checkbox("Landmarks", True, hint="Off: the world "
                                                  "offers no landmark information")
                self.fit_bounds = gui.add_checkbox("Bounds fit the world", True, hint="Off: "
                                                   "keep the bounds as they are now")
                self.clear_tests = gui.add_button("Remove test starts")
                self.fit_view = gui.add_button("Fit view")
                self.token = gui.add_text("Write token", "", visible=self._write_token
                                          is not None)
                self.save = gui.add_button("Save world", icon=viser.Icon.DEVICE_FLOPPY,
                                           disabled=self._read_only)
                self.status = gui.add_markdown("")
                self.problems = gui.add_markdown("")
        self._body.visible = False
        self.edit_mode.on_update(self._by_person(self._on_edit_mode))
        self.tool.on_click(self._by_person(lambda: self.set_tool(str(self.tool.value))))
        self.end_line.on_click(self._by_person(self._end_line))
        self.snap.on_update(self._by_person(self._on_snap))
        self.snap_step.on_update(self._by_person(self._on_snap))
        self.landmark.on_update(self._by_person(self._on_landmark))
        self.name.on_update(self._by_person(
            lambda: self._apply(self.state.set_name, str(self.name.value))))
        self.description.on_update(self._by_person(
            lambda: self._apply(self.state.set_description, str(self.description.value))))
        self.landmarks.on_update(self._by_person(
            lambda: self._apply(self.state.set_landmarks, bool(self.landmarks.value))))
        self.fit_bounds.on_update(self._by_person(self._on_fit_bounds))
        for button, action in (
            (self.delete_wall, self._delete_selected), (self.undo, self.state.undo),
            (self.redo, self.state.redo), (self.new_world, self._new_world),
            (self.clear_tests, self.state.clear_test_starts), (self.fit_view, self.fit_camera),
            (self.save, self.save_world),
        ):
            button.on_click(self._by_person(functools.partial(self._apply, action)))
        self.set_tool("Wall")

    def _by_person(self, handler: Callable[[], Any]) -> Callable[[viser.GuiEvent], None]:
        """Run ``handler`` for a person's change, not for a value the server set."""

        def callback(event: viser.GuiEvent) -> None:
            if event.client_id is not None:
                handler()

        return callback

    @property
    def tool_name(self) -> str:
        return self._tool

    def _world_options(self) -> tuple[str, ...]:
        return (EMPTY_WORLD, *(entry.name for entry in self.storage.list_worlds()))

    def _say(self, message: str) -> None:
        self.message = message
        self.status.content = _escape(message) if message else ""

    # --- panel handlers --------------------------------------------------------------------

    def _on_edit_mode(self) -> None:
        on = bool(self.edit_mode.value)
        with self._lock:
            if self._closed:
                return
            self._body.visible = on
            self._scene.root.visible = on
            # the draft alone: the session (its world, robot, rays, regions) is hidden in this
            # tab while it is edited, and goes on learning
            set_visible_on(self.client.scene, LIVE_ROOT, not on)
            self._pending = None
            if on:
                # viser awaits an async callback (in order) though its stub says sync
                self.client.scene.on_click()(cast(Any, self._on_ground_click))
            else:
                self.client.scene.remove_click_callback(self._on_ground_click)
        self._refresh()

    def set_tool(self, tool: str) -> None:
        with self._lock:
            self._tool = tool if tool in TOOLS else "Wall"
            self._pending = None
            self.tool_hint.content = f"**{self._tool}**: {TOOL_HINTS[self._tool]}. {_DRAG_HINT}"
            self.end_line.visible = self._tool == "Wall"
        self._refresh()

    def _end_line(self) -> None:
        with self._lock:
            self._pending = None
        self._refresh()

    def _on_snap(self) -> None:
        step = float(self.snap_step.value) if self.snap.value else None
        self._apply(self.state.set_snap, step)

    def _on_fit_bounds(self) -> None:
        fit = bool(self.fit_bounds.value)
        self._apply(self.state.fit_bounds if fit else
                    functools.partial(self.state.set_bounds, *self.state.draft.bounds))

    def _on_landmark(self) -> None:
        selected = self.state.selected
        if selected is not None:
            self._apply(self.state.set_landmark, selected, int(self.landmark.value))

    def _delete_selected(self) -> None:
        if self.state.selected is not None:
            self.state.delete_wall(self.state.selected)

    def _new_world(self) -> None:
        choice = str(self.begin_with.value)
        self._pending = None
        if choice == EMPTY_WORLD:
            self.state.new_world()
            self._say("A new, empty world.")
            return
        try:
            world = self.storage.read_world(choice)
        except StorageError as error:
            raise EditError(str(error)) from None
        self.state.load_copy(world)
        self._say(f"A copy of {choice}: save it under a new name.")
        self.fit_camera()

    def fit_camera(self) -> None:
        """Look straight down at the edited world's bounds."""
        xmin, ymin, xmax, ymax = self.state.draft.bounds
        half = max(ymax - ymin, xmax - xmin) / 2 * 1.15
        camera = self.client.camera
        camera.position = ((xmin + xmax) / 2, (ymin + ymax) / 2, half / math.tan(CAMERA_FOV / 2))
        camera.look_at = ((xmin + xmax) / 2, (ymin + ymax) / 2, 0.0)
        camera.up_direction = (0.0, 1.0, 0.0)

    def save_world(self) -> None:
        """Save the world under its name into the user worlds folder (refused while it has
        problems); then ``on_saved(name)``."""
        if self._read_only:
            raise EditError("saving is off on this server (writes need a token it lacks)")
        if self._write_token is not None and not same_token(str(self.token.value),
                                                            self._write_token):
            raise EditError("saving needs the server's write token (printed at its start)")
        try:
            world = self.state.to_world()
        except WorldError as error:
            count = len(error.problems)
            raise EditError(f"fix the {count} problem{'s' * (count > 1)} first") from None
        name = world.name
        try:
            exists = self.storage.find_world(name).origin == "user"
        except StorageError:
            exists = False
        if exists and self._confirm_replace != name:
            self._confirm_replace = name
            self._say(f"A world {name!r} exists: click Save world again to replace it.")
            return
        self._confirm_replace = None
        try:
            _, created = self.storage.save_world(world, create=False)
        except StorageError as error:
            raise EditError(str(error)) from None
        self.begin_with.options = self._world_options()
        self._say(f"Saved {name!r} ({'new' if created else 'replaced'}): it is in the world "
                  "lists now.")
        if self._on_saved is not None:
            self._on_saved(name)
