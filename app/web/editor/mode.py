"""Editor mode in the viewer: build a world by clicks and drags, see its problems live, save it.

:func:`attach_editor` gives every tab an "Editor" folder (``client.gui``) and draws the edited
world under ``/editor`` in that tab's scene (``client.scene``), a little above the session's
world. The edited world is an :class:`~app.web.editor.state.EditorState` per tab; a
:class:`ClientEditor` only turns clicks and drags into its operations and draws it (its panel is
:mod:`app.web.editor.gui`, its clicks and drags :mod:`app.web.editor.pointer`, the drawing
:mod:`app.web.editor.drawing`):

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

import threading
import time
from collections.abc import Callable
from typing import Any

import viser

from app.storage import Storage
from app.web.editor.draft import Draft, Point, draft_problems
from app.web.editor.drawing import EditorScene
from app.web.editor.gui import EditorGui, problems_markdown
from app.web.editor.pointer import EditorPointer
from app.web.editor.problems import EditorProblem, highlights
from app.web.editor.state import DEFAULT_SNAP, EditError, EditorState


class ClientEditor(EditorGui, EditorPointer):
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


__all__ = ["ClientEditor", "EditorRegistry", "attach_editor"]
