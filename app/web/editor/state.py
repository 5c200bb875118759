"""The world being edited in the browser: walls, goal, start regions, bounds; undo and redo.

Pure logic, no viser (``app/web/editor/mode.py`` draws an :class:`EditorState` and turns clicks and
drags into its operations). Units are metres.

- A :class:`~app.web.editor.draft.Draft` is one immutable snapshot of the edited world. Every
  operation builds a new draft; the previous one goes on a bounded undo history
  (:data:`MAX_HISTORY`). A *gesture* (a drag: :meth:`EditorState.begin_gesture` ...
  :meth:`EditorState.end_gesture`) makes one undo entry however many updates it had, and its
  moves are measured from where it began.
- Walls get the next free landmark id when they are made; an id another wall has is refused
  (:class:`EditError`, whose message says why and what is free).
- Points snap to existing wall ends within :data:`JOIN_RADIUS` (so rooms close), else to the
  grid when a snap step is set.
- :meth:`EditorState.problems` is the live validation: the draft's JSON goes through
  :func:`sim.loading.parse_world`, the code of ``rlpr-lab world validate``, so the messages are
  the CLI's; each is mapped to its cause (``walls[3]...`` -> wall 3, ``goal`` -> the goal) for
  the viewer to highlight (:mod:`app.web.editor.problems`).
"""

from __future__ import annotations

import json
import math
from collections import deque
from dataclasses import dataclass, field, replace

from app.web.editor.draft import (
    DEFAULT_NAME,
    Draft,
    EditWall,
    End,
    Point,
    Polygon,
    copy_name,
    draft_of_world,
    draft_problems,
)
from app.web.editor.problems import EditorProblem
from sim.loading import parse_world
from sim.world import MAX_START_REGIONS, MAX_WALLS, World

DEFAULT_SNAP = 0.25
"""Grid step the viewer starts with, m."""
JOIN_RADIUS = 0.2
"""A point this close to an existing wall end lands on it, m."""
MAX_HISTORY = 200
"""Undo steps kept."""
MAX_LANDMARK = 2**31 - 1
_DECIMALS = 9  # snapped coordinates are rounded to this many decimals (0.1 * 3 -> 0.3)


class EditError(ValueError):
    """An operation the editor refuses; the message says why (shown to the person)."""


def _finite(point: Point) -> Point:
    x, y = float(point[0]), float(point[1])
    if not (math.isfinite(x) and math.isfinite(y)):
        raise EditError(f"expected a point on the ground, found ({x:g}, {y:g})")
    return x, y


def _rectangle(a: Point, b: Point, what: str) -> Polygon:
    (x0, x1), (y0, y1) = sorted((a[0], b[0])), sorted((a[1], b[1]))
    if x1 - x0 < 1e-6 or y1 - y0 < 1e-6:
        raise EditError(f"{what} needs two corners that differ in x and in y; "
                        f"found ({a[0]:g}, {a[1]:g}) and ({b[0]:g}, {b[1]:g})")
    return (x0, y0), (x1, y0), (x1, y1), (x0, y1)


def _shifted(polygon: Polygon, dx: float, dy: float) -> Polygon:
    return tuple((round(x + dx, _DECIMALS), round(y + dy, _DECIMALS)) for x, y in polygon)


@dataclass
class EditorState:
    """The edited world with its history, selection and snapping (one per browser tab)."""

    draft: Draft = field(default_factory=Draft)
    snap_step: float | None = DEFAULT_SNAP
    """Grid step for new and moved points, m; ``None``: no grid."""
    max_history: int = MAX_HISTORY
    selected: int | None = None
    """Index of the selected wall (its landmark id is editable)."""
    version: int = 0
    """Counts changes (of the draft, by operations, undo and redo)."""
    _undo: deque[Draft] = field(init=False, repr=False)
    _redo: list[Draft] = field(init=False, repr=False, default_factory=list)
    _gesture_base: Draft | None = field(init=False, repr=False, default=None)
    _gesture_recorded: bool = field(init=False, repr=False, default=False)
    _checked: tuple[Draft, list[EditorProblem]] | None = field(init=False, repr=False,
                                                               default=None)

    def __post_init__(self) -> None:
        self._undo = deque(maxlen=self.max_history)

    # --- history ---------------------------------------------------------------------------

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    def _commit(self, new: Draft) -> None:
        if new == self.draft:
            return
        if self._gesture_base is None or not self._gesture_recorded:
            self._undo.append(self.draft)
            self._redo.clear()
            self._gesture_recorded = self._gesture_base is not None
        self.draft = new
        self._changed()

    def _changed(self) -> None:
        self.version += 1
        if self.selected is not None and self.selected >= len(self.draft.walls):
            self.selected = None

    def undo(self) -> bool:
        """Go back one change; False when there is none."""
        self.end_gesture()
        if not self._undo:
            return False
        self._redo.append(self.draft)
        self.draft = self._undo.pop()
        self._changed()
        return True

    def redo(self) -> bool:
        """Re-apply the last undone change; False when there is none."""
        self.end_gesture()
        if not self._redo:
            return False
        self._undo.append(self.draft)
        self.draft = self._redo.pop()
        self._changed()
        return True

    def begin_gesture(self) -> None:
        """Start a drag: its changes make one undo entry; moves count from this draft."""
        self.end_gesture()
        self._gesture_base = self.draft
        self._gesture_recorded = False

    def end_gesture(self) -> None:
        self._gesture_base = None
        self._gesture_recorded = False

    @property
    def _base(self) -> Draft:
        return self._gesture_base if self._gesture_base is not None else self.draft

    # --- snapping --------------------------------------------------------------------------

    def set_snap(self, step: float | None) -> None:
        if step is not None and not (math.isfinite(step) and 0.001 <= step <= 100):
            raise EditError(f"snap step: expected 0.001 to 100 m, found {step:g}")
        self.snap_step = step

    def snap(self, point: Point) -> Point:
        """``point`` on the grid (unchanged without a snap step)."""
        x, y = _finite(point)
        if self.snap_step is None:
            return x, y
        s = self.snap_step
        return round(round(x / s) * s, _DECIMALS), round(round(y / s) * s, _DECIMALS)

    def snap_delta(self, dx: float, dy: float) -> Point:
        """A move by whole grid steps (so shapes on the grid stay on it)."""
        return self.snap((dx, dy))

    def place(self, point: Point, *, skip_wall: int | None = None) -> Point:
        """Where a wall end put at ``point`` lands: on the nearest wall end within
        :data:`JOIN_RADIUS` (other than those of wall ``skip_wall``), else on the grid."""
        point = _finite(point)
        ends = [p for i, w in enumerate(self.draft.walls) if i != skip_wall
                for p in (w.start, w.end)]
        near = min(ends, key=lambda p: math.dist(p, point), default=None)
        if near is not None and math.dist(near, point) <= JOIN_RADIUS:
            return near
        return self.snap(point)

    # --- walls -----------------------------------------------------------------------------

    def _wall_index(self, index: int) -> int:
        if not 0 <= index < len(self.draft.walls) or index >= len(self._base.walls):
            raise EditError(f"no wall {index}: the world has {len(self.draft.walls)} walls")
        return index

    def next_free_landmark(self) -> int:
        used = {w.landmark for w in self.draft.walls}
        return next(i for i in range(len(used) + 1) if i not in used)

    def _with_wall(self, index: int, wall: EditWall | None) -> None:
        walls = list(self.draft.walls)
        if wall is None:
            del walls[index]
        else:
            walls[index] = wall
        self._commit(replace(self.draft, walls=tuple(walls)))

    def add_wall(self, a: Point, b: Point) -> int:
        """A wall from ``a`` to ``b`` (placed, see :meth:`place`) with the next free landmark
        id; selects it and returns its index."""
        if len(self.draft.walls) >= MAX_WALLS:
            raise EditError(f"a world has at most {MAX_WALLS} walls")
        start, end = self.place(a), self.place(b)
        if math.dist(start, end) < 1e-6:
            raise EditError(f"a wall needs two different points; both ends fell on "
                            f"({start[0]:g}, {start[1]:g})")
        wall = EditWall(start, end, self.next_free_landmark())
        self._commit(replace(self.draft, walls=(*self.draft.walls, wall)))
        self.selected = len(self.draft.walls) - 1
        return self.selected

    def move_endpoint(self, index: int, which: End, point: Point) -> Point:
        """Put one end of wall ``index`` at ``point`` (placed); returns where it landed."""
        wall = self.draft.walls[self._wall_index(index)]
        landed = self.place(point, skip_wall=index)
        moved = replace(wall, start=landed) if which == "start" else replace(wall, end=landed)
        self._with_wall(index, moved)
        return landed

    def move_wall(self, index: int, dx: float, dy: float) -> None:
        """Shift wall ``index`` by whole grid steps (from where a gesture began)."""
        base = self._base.walls[self._wall_index(index)]
        sx, sy = self.snap_delta(dx, dy)
        start, end = _shifted((base.start, base.end), sx, sy)
        self._with_wall(index, replace(self.draft.walls[index], start=start, end=end))

    def select(self, index: int | None) -> None:
        self.selected = None if index is None else self._wall_index(index)

    def delete_wall(self, index: int) -> None:
        self._wall_index(index)
        selected = self.selected
        self._with_wall(index, None)
        if selected is not None:
            self.selected = None if selected == index else selected - (selected > index)

    def set_landmark(self, index: int, landmark: int) -> None:
        """Give wall ``index`` landmark id ``landmark``; refused when another wall has it."""
        wall = self.draft.walls[self._wall_index(index)]
        if isinstance(landmark, bool) or not isinstance(landmark, int) \
                or not 0 <= landmark <= MAX_LANDMARK:
            raise EditError(f"landmark id: expected a whole number 0 to {MAX_LANDMARK}, "
                            f"found {landmark!r}")
        for other, w in enumerate(self.draft.walls):
            if other != index and w.landmark == landmark:
                raise EditError(f"landmark id {landmark} is taken by wall {other}; ids are "
                                f"unique (next free: {self.next_free_landmark()})")
        self._with_wall(index, replace(wall, landmark=landmark))

    # --- goal and start regions ------------------------------------------------------------

    def set_goal_rect(self, a: Point, b: Point) -> None:
        """The goal becomes the rectangle with corners ``a`` and ``b`` (on the grid)."""
        goal = _rectangle(self.snap(a), self.snap(b), "a goal")
        self._commit(replace(self.draft, goal=goal))

    def move_goal(self, dx: float, dy: float) -> None:
        base = self._base.goal
        if base is None or self.draft.goal is None:
            raise EditError("there is no goal to move; draw one first")
        self._commit(replace(self.draft, goal=_shifted(base, *self.snap_delta(dx, dy))))

    def delete_goal(self) -> None:
        self._commit(replace(self.draft, goal=None))

    def _start_index(self, index: int) -> int:
        count = len(self.draft.start_regions)
        if not 0 <= index < count or index >= len(self._base.start_regions):
            raise EditError(f"no start region {index}: the world has {count}")
        return index

    def add_start_rect(self, a: Point, b: Point) -> int:
        """A start region: the rectangle with corners ``a`` and ``b``; returns its index."""
        if len(self.draft.start_regions) >= MAX_START_REGIONS:
            raise EditError(f"a world has at most {MAX_START_REGIONS} start regions")
        region = _rectangle(self.snap(a), self.snap(b), "a start region")
        self._commit(replace(self.draft, start_regions=(*self.draft.start_regions, region)))
        return len(self.draft.start_regions) - 1

    def move_start(self, index: int, dx: float, dy: float) -> None:
        base = self._base.start_regions[self._start_index(index)]
        regions = list(self.draft.start_regions)
        regions[index] = _shifted(base, *self.snap_delta(dx, dy))
        self._commit(replace(self.draft, start_regions=tuple(regions)))

    def delete_start(self, index: int) -> None:
        regions = list(self.draft.start_regions)
        del regions[self._start_index(index)]
        self._commit(replace(self.draft, start_regions=tuple(regions)))

    def clear_test_starts(self) -> None:
        self._commit(replace(self.draft, test_starts=()))

    # --- the world as a whole --------------------------------------------------------------

    def set_name(self, name: str) -> None:
        """Any text; the validator says when it is not a valid name."""
        self._commit(replace(self.draft, name=name))

    def set_description(self, description: str) -> None:
        self._commit(replace(self.draft, description=description))

    def set_landmarks(self, on: bool) -> None:
        """Landmarks on: every wall reports its id; off: the world has no landmark
        information (the ids are kept for when they come back on)."""
        self._commit(replace(self.draft, landmarks=bool(on)))

    def set_bounds(self, xmin: float, ymin: float, xmax: float, ymax: float) -> None:
        """Fixed bounds (they no longer grow to fit)."""
        values = [float(v) for v in (xmin, ymin, xmax, ymax)]
        if not all(math.isfinite(v) for v in values) or not (xmin < xmax and ymin < ymax):
            raise EditError(f"bounds: expected finite xmin < xmax and ymin < ymax, found "
                            f"x {xmin:g}..{xmax:g}, y {ymin:g}..{ymax:g}")
        self._commit(replace(self.draft, fixed_bounds=(values[0], values[1], values[2],
                                                       values[3])))

    def fit_bounds(self) -> None:
        """Bounds grow (and shrink) to fit everything again."""
        self._commit(replace(self.draft, fixed_bounds=None))

    def new_world(self, name: str = DEFAULT_NAME) -> None:
        """Start over with an empty world (undo brings the old one back)."""
        self._commit(Draft(name=name))
        self.selected = None

    def load_copy(self, world: World, name: str | None = None) -> None:
        """Edit a copy of ``world``, named ``name`` (default :func:`copy_name`)."""
        self._commit(draft_of_world(world, copy_name(world.name) if name is None else name))
        self.selected = None

    def problems(self) -> list[EditorProblem]:
        """The validator's problems of the current draft (empty: it can be saved)."""
        if self._checked is None or self._checked[0] is not self.draft:
            self._checked = (self.draft, draft_problems(self.draft))
        return self._checked[1]

    def to_world(self) -> World:
        """The draft as a checked :class:`~sim.world.World`; :class:`WorldError` when it has
        problems."""
        return parse_world(json.dumps(self.draft.document()).encode(), self.draft.source)
