"""Drawing the edited world under ``/editor`` in one tab's scene, with pointer callbacks.

The edited world's bounds are a white sheet with a grid of the snap step over the session's
world. Walls are thin boxes (clickable, draggable), their ends small spheres (draggable), the goal
and start regions translucent meshes (clickable, draggable), test starts small dark spheres.
Causes of problems are red, the selected wall black. Everything sits a little above the
session's world (z 0.06..0.13 m), so it shows over it. Nodes are kept and updated in place
(a drag keeps its node: removing it would end the drag); only what changed is sent.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Coroutine
from typing import Any, Protocol

import numpy as np
import viser

from app.web.editor.draft import Draft, EditWall, End, Point, Polygon
from app.web.editor.problems import Highlights
from app.web.scene.world_scene import landmark_colour, polygon_mesh

ROOT = "/editor"
WALL_THICKNESS = 0.12
WALL_HEIGHT = 0.04
END_RADIUS = 0.12
_PAPER_Z, _GRID_Z, _BOUNDS_Z = 0.052, 0.054, 0.056
_START_Z, _GOAL_Z, _WALL_Z, _TEST_Z, _END_Z, _PENDING_Z = 0.06, 0.065, 0.09, 0.1, 0.12, 0.13
PROBLEM_COLOUR = (220, 30, 30)
SELECTED_COLOUR = (20, 20, 20)
NO_LANDMARK_COLOUR = (110, 110, 110)
END_COLOUR = (70, 70, 80)
GOAL_COLOUR = (40, 180, 60)
START_COLOUR = (90, 130, 220)
BOUNDS_COLOUR = (150, 150, 150)

DragTarget = tuple[str, int, End | None]
"""What is dragged: ``("wall" | "end" | "goal" | "start", index, "start" | "end" | None)``."""
Vec3 = tuple[float, float, float]


class SceneEvents(Protocol):
    """What the scene reports (``app.web.editor.mode.ClientEditor`` implements it)."""

    def wall_clicked(self, index: int) -> None: ...
    def goal_clicked(self) -> None: ...
    def start_clicked(self, index: int) -> None: ...
    def dragged(self, target: DragTarget, phase: str, start: Vec3, now: Vec3) -> None: ...


def wall_pose(wall: EditWall) -> tuple[Vec3, tuple[float, float, float, float], float]:
    """Centre, rotation (about z) and length of a wall's box."""
    (x0, y0), (x1, y1) = wall.start, wall.end
    angle = math.atan2(y1 - y0, x1 - x0)
    centre = ((x0 + x1) / 2, (y0 + y1) / 2, _WALL_Z)
    rotation = (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))
    return centre, rotation, math.dist(wall.start, wall.end)


def _update(handle: Any, cache: dict[str, Any], **props: Any) -> None:
    """Assign only the properties that changed since the last draw."""
    for key, value in props.items():
        if cache.get(key) != value:
            cache[key] = value
            setattr(handle, key, np.asarray(value, np.float32) if key == "vertices" else value)


class EditorScene:
    """The ``/editor`` subtree of one client's scene."""

    def __init__(self, scene: viser.SceneApi, events: SceneEvents) -> None:
        self._scene = scene
        self._events = events
        self.root = scene.add_frame(ROOT, show_axes=False, visible=False)
        self._bounds = scene.add_line_segments(
            f"{ROOT}/bounds", np.zeros((4, 2, 3), np.float32), BOUNDS_COLOUR, thickness=0.04)
        self._bounds_drawn: tuple[float, ...] | None = None
        self._sheet: list[viser.SceneNodeHandle] = []
        self._sheet_drawn: tuple[object, ...] | None = None
        self._walls: list[tuple[viser.BoxHandle, dict[str, Any]]] = []
        self._ends: list[tuple[viser.IcosphereHandle, dict[str, Any]]] = []
        self._starts: list[tuple[viser.MeshHandle, dict[str, Any]]] = []
        self._tests: list[tuple[viser.IcosphereHandle, dict[str, Any]]] = []
        self._goal: tuple[viser.MeshHandle, dict[str, Any]] | None = None
        self._pending = scene.add_icosphere(
            f"{ROOT}/pending", radius=END_RADIUS * 1.2, color=(230, 120, 0),
            position=(0.0, 0.0, _PENDING_Z), visible=False, cast_shadow=False,
            receive_shadow=False)

    def draw(self, draft: Draft, selected: int | None, marks: Highlights,
             pending: Point | None, snap_step: float | None) -> None:
        self._draw_sheet(draft.bounds, snap_step)
        self._draw_bounds(draft.bounds)
        self._draw_walls(draft, selected, marks)
        self._draw_goal(draft.goal, marks.goal)
        self._draw_regions(draft.start_regions, marks.start_regions)
        self._draw_tests(draft.test_starts, marks.test_starts)
        if pending is None:
            self._pending.visible = False
        else:
            self._pending.position = (pending[0], pending[1], _PENDING_Z)
            self._pending.visible = True

    def _draw_sheet(self, bounds: tuple[float, float, float, float],
                    snap_step: float | None) -> None:
        """A white sheet over the bounds (hiding the session's world) with the snap grid."""
        if (bounds, snap_step) == self._sheet_drawn:
            return
        self._sheet_drawn = (bounds, snap_step)
        for node in self._sheet:
            node.remove()
        xmin, ymin, xmax, ymax = bounds
        corners = ((xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax))
        centre = ((xmin + xmax) / 2, (ymin + ymax) / 2, _GRID_Z)
        self._sheet = [
            self._mesh(f"{ROOT}/sheet", corners, _PAPER_Z, (255, 255, 255), 0.92),
            self._scene.add_grid(
                f"{ROOT}/grid", width=xmax - xmin, height=ymax - ymin, plane="xy",
                position=centre, cell_size=snap_step or 0.5, section_size=1.0,
                cell_color=(228, 228, 228), section_color=(196, 196, 196), shadow_opacity=0.0),
        ]

    def _draw_bounds(self, bounds: tuple[float, float, float, float]) -> None:
        if bounds == self._bounds_drawn:
            return
        self._bounds_drawn = bounds
        xmin, ymin, xmax, ymax = bounds
        corners = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]
        points = np.array([[(*corners[i], _BOUNDS_Z), (*corners[(i + 1) % 4], _BOUNDS_Z)]
                           for i in range(4)], dtype=np.float32)
        self._bounds.points = points

    # --- walls and their ends --------------------------------------------------------------

    def _draw_walls(self, draft: Draft, selected: int | None, marks: Highlights) -> None:
        walls = draft.walls
        self._resize(self._walls, len(walls), self._add_wall)
        self._resize(self._ends, 2 * len(walls), self._add_end)
        for index, wall in enumerate(walls):
            centre, wxyz, length = wall_pose(wall)
            if index in marks.walls:
                colour = PROBLEM_COLOUR
            elif index == selected:
                colour = SELECTED_COLOUR
            elif draft.landmarks:
                colour = landmark_colour(wall.landmark)
            else:
                colour = NO_LANDMARK_COLOUR
            width = WALL_THICKNESS * (1.6 if index == selected else 1.0)
            handle, cache = self._walls[index]
            _update(handle, cache, position=centre, wxyz=wxyz, color=colour,
                    dimensions=(max(length, 1e-3), width, WALL_HEIGHT))
            for k, point in enumerate((wall.start, wall.end)):
                end, end_cache = self._ends[2 * index + k]
                _update(end, end_cache, position=(point[0], point[1], _END_Z))

    def _resize(self, nodes: list[Any], count: int, add: Callable[[int], Any]) -> None:
        while len(nodes) > count:
            nodes.pop()[0].remove()
        while len(nodes) < count:
            nodes.append((add(len(nodes)), {}))

    def _add_wall(self, index: int) -> viser.BoxHandle:
        box = self._scene.add_box(f"{ROOT}/walls/{index}", dimensions=(1.0, WALL_THICKNESS,
                                  WALL_HEIGHT), color=NO_LANDMARK_COLOUR, cast_shadow=False,
                                  receive_shadow=False)
        box.on_click(self._clicked(lambda: self._events.wall_clicked(index)))
        box.on_drag(self._drag(("wall", index, None)))
        return box

    def _add_end(self, slot: int) -> viser.IcosphereHandle:
        index, which = divmod(slot, 2)
        sphere = self._scene.add_icosphere(
            f"{ROOT}/ends/{index}-{('start', 'end')[which]}", radius=END_RADIUS,
            color=END_COLOUR, subdivisions=2, cast_shadow=False, receive_shadow=False)
        sphere.on_drag(self._drag(("end", index, "start" if which == 0 else "end")))
        return sphere

    # --- goal, start regions, test starts --------------------------------------------------

    def _mesh(self, name: str, polygon: Polygon, z: float, colour: tuple[int, int, int],
              opacity: float) -> viser.MeshHandle:
        vertices, faces = polygon_mesh(np.asarray(polygon, dtype=np.float64), z)
        return self._scene.add_mesh_simple(name, vertices, faces, color=colour,
                                           opacity=opacity, side="front", cast_shadow=False,
                                           receive_shadow=False)

    def _region_props(self, polygon: Polygon, z: float, red: bool,
                      colour: tuple[int, int, int], cache: dict[str, Any],
                      handle: viser.MeshHandle) -> None:
        vertices, _ = polygon_mesh(np.asarray(polygon, dtype=np.float64), z)
        if len(vertices) != len(cache.get("vertices", vertices)):
            raise _Rebuild
        _update(handle, cache, vertices=vertices.tolist(),
                color=PROBLEM_COLOUR if red else colour)

    def _draw_goal(self, goal: Polygon | None, red: bool) -> None:
        if goal is None:
            if self._goal is not None:
                self._goal[0].remove()
                self._goal = None
            return
        if self._goal is not None:
            try:
                self._region_props(goal, _GOAL_Z, red, GOAL_COLOUR, self._goal[1], self._goal[0])
                return
            except _Rebuild:
                self._goal[0].remove()
        handle = self._mesh(f"{ROOT}/goal", goal, _GOAL_Z, GOAL_COLOUR, 0.5)
        handle.on_click(self._clicked(self._events.goal_clicked))
        handle.on_drag(self._drag(("goal", 0, None)))
        self._goal = (handle, {})
        self._region_props(goal, _GOAL_Z, red, GOAL_COLOUR, self._goal[1], handle)

    def _draw_regions(self, regions: tuple[Polygon, ...], red: frozenset[int]) -> None:
        while len(self._starts) > len(regions):
            self._starts.pop()[0].remove()
        for index, region in enumerate(regions):
            if index < len(self._starts):
                handle, cache = self._starts[index]
                try:
                    self._region_props(region, _START_Z, index in red, START_COLOUR, cache,
                                       handle)
                    continue
                except _Rebuild:
                    handle.remove()
            handle = self._mesh(f"{ROOT}/start/{index}", region, _START_Z, START_COLOUR, 0.35)
            handle.on_click(self._clicked(functools.partial(self._events.start_clicked, index)))
            handle.on_drag(self._drag(("start", index, None)))
            entry: tuple[viser.MeshHandle, dict[str, Any]] = (handle, {})
            if index < len(self._starts):
                self._starts[index] = entry
            else:
                self._starts.append(entry)
            self._region_props(region, _START_Z, index in red, START_COLOUR, entry[1], handle)

    def _draw_tests(self, poses: tuple[tuple[float, float, float], ...],
                    red: frozenset[int]) -> None:
        self._resize(self._tests, len(poses), lambda i: self._scene.add_icosphere(
            f"{ROOT}/tests/{i}", radius=0.08, color=END_COLOUR, cast_shadow=False,
            receive_shadow=False))
        for index, (x, y, _) in enumerate(poses):
            handle, cache = self._tests[index]
            _update(handle, cache, position=(x, y, _TEST_Z),
                    color=PROBLEM_COLOUR if index in red else END_COLOUR)

    # --- callbacks -------------------------------------------------------------------------

    @staticmethod
    def _clicked(handler: Callable[[], None]) -> Callable[[Any], Coroutine[Any, Any, None]]:
        async def callback(_event: Any) -> None:  # async: viser keeps the order of events
            handler()

        return callback

    def _drag(self, target: DragTarget) -> Callable[[Any], Coroutine[Any, Any, None]]:
        async def callback(event: viser.SceneNodeDragEvent[Any]) -> None:
            self._events.dragged(target, event.phase, event.start_position, event.end_position)

        return callback


class _Rebuild(Exception):
    """A polygon's triangulation changed size: its mesh node is made anew."""
