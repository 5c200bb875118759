"""Pointer input of a tab's editor: clicks on the ground, on walls, the goal and start regions,
and drags of any of them.

:class:`EditorPointer` is the scene side of :class:`~app.web.editor.mode.ClientEditor` (the
:class:`~app.web.editor.drawing.SceneEvents` the drawing reports to): a ground click
(``scene.on_click``: the ray met with z = 0, :func:`ground_point`) places wall points, goal
and start region corners with the current tool; clicks on what is drawn select or delete it; a
drag is one undo step (one gesture of the edited world).
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import viser

from app.web.editor.draft import End, Point
from app.web.editor.drawing import SceneEvents
from app.web.editor.state import EditError, EditorState


def ground_point(origin: tuple[float, float, float],
                 direction: tuple[float, float, float]) -> Point | None:
    """Where a click's ray meets the ground (z = 0); ``None`` if it never does."""
    if direction[2] >= -1e-9:
        return None
    t = -origin[2] / direction[2]
    if t < 0:
        return None
    return origin[0] + t * direction[0], origin[1] + t * direction[1]


class EditorPointer(SceneEvents):
    """The clicks and drags of one tab's editor (a part of
    :class:`~app.web.editor.mode.ClientEditor`)."""

    # what it uses of the editor (set in ClientEditor.__init__, or its methods)
    state: EditorState
    last_ground_point: Point | None
    _lock: threading.RLock
    _tool: str
    _pending: Point | None
    _grab: Point | None
    _end_base: Point
    _apply: Callable[..., bool]
    _say: Callable[[str], None]
    _refresh: Callable[[], None]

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
