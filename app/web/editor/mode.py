"""Editor mode in the viewer: build a world by clicks and drags, see its problems live, save it.

:func:`attach_editor` gives every tab an "Editor" folder (``client.gui``) and draws the edited
world under ``/editor`` in that tab's scene (``client.scene``), a little above the session's
world. The edited world is an :class:`~app.web.editor.state.EditorState` per tab; this module
only turns clicks and drags into its operations and draws it:

- ground clicks (``scene.on_click``: the ray met with z = 0) place wall points, goal and start
  region corners; clicks on walls, the goal and start regions select or delete them;
- walls (thin boxes), their ends (small spheres), the goal and start regions (translucent
  meshes) can be dragged in any tool; a drag is one undo step;
- the problems of the validator (``rlpr-lab world validate``) are listed in the panel, each
  naming its cause, and their causes are drawn red; they are computed in a thread of the tab
  (latest change first), so drags stay smooth;
- *Save world* writes the world to the user worlds folder (:class:`app.storage.Storage`) and
  calls ``on_saved(name)`` so the app can refresh its world dropdowns.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections.abc import Callable
from typing import Any, cast

import viser

from app.api.deps import same_token
from app.storage import Storage, StorageError
from app.web.editor.drawing import EditorScene, SceneEvents
from app.web.editor.problems import EditorProblem, highlights
from app.web.editor.state import (
    DEFAULT_SNAP,
    Draft,
    EditError,
    EditorState,
    End,
    Point,
    draft_problems,
)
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


def ground_point(origin: tuple[float, float, float],
                 direction: tuple[float, float, float]) -> Point | None:
    """Where a click's ray meets the ground (z = 0); ``None`` if it never does."""
    if direction[2] >= -1e-9:
        return None
    t = -origin[2] / direction[2]
    if t < 0:
        return None
    return origin[0] + t * direction[0], origin[1] + t * direction[1]


def problems_markdown(problems: list[EditorProblem]) -> str:
    if not problems:
        return "**No problems**: ready to save and train."
    lines = [f"**{len(problems)} problem{'s' * (len(problems) > 1)}** (red in the scene):"]
    lines += [f"- **{_escape(p.cause.label)}**: {_escape(str(p.problem))}" for p in problems]
    return "\n".join(lines)


def _escape(text: str) -> str:
    return "".join(f"\\{c}" if c in "\\`*_[]<>#|~" else c for c in text)


class ClientEditor(SceneEvents):
    """The editor of one tab: its state, panel, drawing and event handlers."""

    def __init__(self, client: viser.ClientHandle, storage: Storage, *,
                 on_saved: Callable[[str], None] | None = None,
                 write_token: str | None = None, read_only: bool = False) -> None:
        self.client = client
        self.storage = storage
        self.state = EditorState(snap_step=DEFAULT_SNAP)
        self.last_ground_point: Point | None = None
        self.message = ""
        self._on_saved = on_saved
        self._write_token = write_token
        self._read_only = read_only
        self._lock = threading.RLock()
        self._tool = "Wall"
        self._pending: Point | None = None  # first point of a two-click tool
        self._grab: Point | None = None  # where the current drag began on the ground
        self._checked: tuple[Draft, list[EditorProblem]] | None = None
        self._confirm_replace: str | None = None
        self._end_base: Point = (0.0, 0.0)
        self._wake = threading.Event()
        self._closed = False
        self._scene = EditorScene(client.scene, self)
        self._build_panel(client.gui)
        self._validator = threading.Thread(target=self._validate_loop, daemon=True,
                                           name=f"editor-validate-{client.client_id}")
        self._validator.start()
        self._refresh()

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

    # --- applying operations ---------------------------------------------------------------

    def _apply(self, operation: Callable[..., Any], *args: Any) -> bool:
        """Run one operation on the state; a refusal becomes the status message."""
        with self._lock:
            try:
                operation(*args)
            except EditError as error:
                self._say(f"Refused: {error}")
                self._refresh()
                return False
            self._refresh()
            return True

    def _say(self, message: str) -> None:
        self.message = message
        self.status.content = _escape(message) if message else ""

    def _refresh(self) -> None:
        """Draw the draft, bring the panel in line with it, ask for a validation."""
        with self._lock:
            if self._closed:  # a click handled after its tab went: nothing to draw on
                return
            draft, state = self.state.draft, self.state
            marks = highlights(self._checked[1]) if self._checked else highlights([])
            self._scene.draw(draft, state.selected, marks, self._pending, state.snap_step)
            _set(self.name, draft.name)
            _set(self.description, draft.description)
            _set(self.landmarks, draft.landmarks)
            _set(self.fit_bounds, draft.fixed_bounds is None)
            self.undo.disabled, self.redo.disabled = not state.can_undo, not state.can_redo
            selected = state.selected
            self.landmark.disabled = self.delete_wall.disabled = selected is None
            if selected is None:
                self.selection.content = "No wall selected (tool *Select*, then click one)."
            else:
                wall = draft.walls[selected]
                self.selection.content = (
                    f"**Wall {selected}**: ({wall.start[0]:g}, {wall.start[1]:g}) to "
                    f"({wall.end[0]:g}, {wall.end[1]:g})")
                _set(self.landmark, wall.landmark)
        self._wake.set()

    def _validate_loop(self) -> None:
        while True:
            self._wake.wait()
            if self._closed:
                return
            self._wake.clear()
            draft = self.state.draft
            if self._checked is not None and self._checked[0] is draft:
                continue
            problems = draft_problems(draft)  # slow part, outside the lock
            with self._lock:
                if self._closed or self.state.draft is not draft:
                    continue  # a newer draft is waiting
                self._checked = (draft, problems)
                self.problems.content = problems_markdown(problems)
                self._scene.draw(draft, self.state.selected, highlights(problems),
                                 self._pending, self.state.snap_step)

    def wait_validated(self, timeout: float = 10.0) -> list[EditorProblem]:
        """The problems of the current draft once the validator has them (tests, saving)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            checked = self._checked
            if checked is not None and checked[0] is self.state.draft:
                return checked[1]
            time.sleep(0.02)
        raise TimeoutError("the editor's validation did not finish")

    def close(self) -> None:
        with self._lock:  # after a draw in progress, before any other
            self._closed = True
        self._wake.set()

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

    # --- scene events (async: viser keeps their order) -------------------------------------

    async def _on_ground_click(self, event: viser.SceneClickEvent) -> None:
        point = ground_point(event.ray_origin, event.ray_direction)
        if point is None:
            return
        self.ground_click(point)

    def ground_click(self, point: Point) -> None:
        """A click on the ground at ``point`` (world metres) with the current tool."""
        with self._lock:
            self.last_ground_point = point
            tool, pending = self._tool, self._pending
            if tool not in ("Wall", "Goal", "Start"):
                return
            if pending is None:
                try:
                    self._pending = (self.state.place(point) if tool == "Wall"
                                     else self.state.snap(point))
                except EditError as error:
                    self._say(f"Refused: {error}")
                self._refresh()
                return
            operation = {"Wall": self.state.add_wall, "Goal": self.state.set_goal_rect,
                         "Start": self.state.add_start_rect}[tool]
            if self._apply(operation, pending, point):
                self._pending = self._next_pending(tool, point)
                self._refresh()

    def _next_pending(self, tool: str, point: Point) -> Point | None:
        """Walls chain from the last end unless it closed onto an existing end."""
        if tool != "Wall":
            return None
        walls = self.state.draft.walls
        end = walls[-1].end
        joined = any(end in (w.start, w.end) for w in walls[:-1])
        return None if joined else end

    def wall_clicked(self, index: int) -> None:
        if self._tool == "Select":
            self._apply(self.state.select, index)
        elif self._tool == "Delete":
            self._apply(self.state.delete_wall, index)

    def goal_clicked(self) -> None:
        if self._tool == "Delete":
            self._apply(self.state.delete_goal)

    def start_clicked(self, index: int) -> None:
        if self._tool == "Delete":
            self._apply(self.state.delete_start, index)

    def dragged(self, target: tuple[str, int, End | None], phase: str,
                start: tuple[float, float, float], now: tuple[float, float, float]) -> None:
        """One phase of a drag of ``target`` ("wall", "end", "goal" or "start", its index and
        for ends which one); ``start`` is where the drag began, ``now`` the pointer."""
        kind, index, which = target
        with self._lock:
            if phase == "start" or self._grab is None:
                self.state.begin_gesture()
                self._grab = (start[0], start[1])
                self._pending = None
                if kind == "end" and 0 <= index < len(self.state.draft.walls):
                    wall = self.state.draft.walls[index]
                    self._end_base = wall.start if which == "start" else wall.end
            dx, dy = now[0] - self._grab[0], now[1] - self._grab[1]
            try:
                if kind == "wall":
                    self.state.move_wall(index, dx, dy)
                elif kind == "end" and which is not None:
                    base = self._end_base
                    self.state.move_endpoint(index, which, (base[0] + dx, base[1] + dy))
                elif kind == "goal":
                    self.state.move_goal(dx, dy)
                elif kind == "start":
                    self.state.move_start(index, dx, dy)
            except EditError as error:
                self._say(f"Refused: {error}")
            if phase == "end":
                self.state.end_gesture()
                self._grab = None
            self._refresh()


def _set(handle: Any, value: Any) -> None:
    if handle.value != value:
        setattr(handle, "value", value)  # noqa: B010  (viser types some values read-only)


class EditorRegistry:
    """The editors of the connected tabs, by client id."""

    def __init__(self) -> None:
        self._editors: dict[int, ClientEditor] = {}
        self._lock = threading.Lock()

    def get(self, client_id: int) -> ClientEditor | None:
        with self._lock:
            return self._editors.get(client_id)

    def all(self) -> list[ClientEditor]:
        with self._lock:
            return list(self._editors.values())

    def add(self, editor: ClientEditor) -> None:
        with self._lock:
            self._editors[editor.client.client_id] = editor

    def remove(self, client_id: int) -> None:
        with self._lock:
            editor = self._editors.pop(client_id, None)
        if editor is not None:
            editor.close()


def attach_editor(server: viser.ViserServer, storage: Storage, *,
                  on_saved: Callable[[str], None] | None = None,
                  write_token: str | None = None, read_only: bool = False) -> EditorRegistry:
    """Give every tab that connects from now on an editor (and free it when the tab goes).

    ``write_token``: Save asks for it (use the API's token when writes need one);
    ``read_only``: Save is off (a server on a network without a token)."""
    registry = EditorRegistry()

    def connect(client: viser.ClientHandle) -> None:
        registry.add(ClientEditor(client, storage, on_saved=on_saved, write_token=write_token,
                                  read_only=read_only))

    def disconnect(client: viser.ClientHandle) -> None:
        registry.remove(client.client_id)

    server.on_client_connect(connect)
    server.on_client_disconnect(disconnect)
    return registry


__all__ = ["ClientEditor", "EditorRegistry", "attach_editor", "ground_point"]
