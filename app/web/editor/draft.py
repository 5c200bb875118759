"""The edited world as one immutable snapshot, a :class:`Draft`, and what is read off it.

A draft holds walls (each with its unique landmark id, :class:`EditWall`), goal, start regions,
test starts and bounds (set by hand, or :func:`fitted_bounds`); :meth:`Draft.document` is its
world JSON, :func:`draft_of_world` the draft of a loaded world, :func:`draft_problems` the
validator's problems of it. The operations that make new drafts, undo and redo, are
:class:`~app.web.editor.state.EditorState`'s. Units are metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from app.web.editor.problems import EditorProblem, world_problems
from sim.world import MAX_WALLS, World

Point = tuple[float, float]
"""``(x, y)`` in metres."""
Polygon = tuple[Point, ...]
Bounds = tuple[float, float, float, float]
"""``(xmin, ymin, xmax, ymax)`` in metres."""
End = Literal["start", "end"]

DEFAULT_NAME = "my-world"
DEFAULT_CANVAS: Bounds = (0.0, 0.0, 10.0, 8.0)
"""Bounds of a world with nothing in it yet, m."""
BOUNDS_MARGIN = 0.5
"""Fitted bounds leave this much room around everything, m (then round out to 0.5 m)."""


@dataclass(frozen=True)
class EditWall:
    """A wall of the draft. ``landmark`` is always a unique id here; it is written as null
    when the world has no landmarks."""

    start: Point
    end: Point
    landmark: int


@dataclass(frozen=True)
class Draft:
    """One immutable snapshot of the edited world."""

    name: str = DEFAULT_NAME
    description: str = ""
    landmarks: bool = True
    walls: tuple[EditWall, ...] = ()
    goal: Polygon | None = None
    start_regions: tuple[Polygon, ...] = ()
    test_starts: tuple[tuple[float, float, float], ...] = ()
    """Fixed test poses ``(x, y, theta)`` kept from a copied world (training draws random
    ones when there are none)."""
    fixed_bounds: Bounds | None = None
    """Bounds set by hand; ``None``: they grow to fit everything (:func:`fitted_bounds`)."""

    def points(self) -> list[Point]:
        """Every point of the draft: wall ends, goal, start region and test start vertices."""
        points = [p for wall in self.walls for p in (wall.start, wall.end)]
        points += list(self.goal or ())
        points += [p for region in self.start_regions for p in region]
        points += [(x, y) for x, y, _ in self.test_starts]
        return points

    @property
    def bounds(self) -> Bounds:
        return self.fixed_bounds if self.fixed_bounds is not None else fitted_bounds(self)

    @property
    def source(self) -> str:
        """How messages name the draft (like the file it would be)."""
        return f"{self.name or 'world'}.json"

    def document(self) -> dict[str, Any]:
        """The world JSON document of this draft (``goal`` missing while there is none)."""
        xmin, ymin, xmax, ymax = self.bounds
        doc: dict[str, Any] = {
            "schema_version": 1,
            "name": self.name,
            "description": self.description,
            "bounds": {"xmin": xmin, "ymin": ymin, "xmax": xmax, "ymax": ymax},
            "landmarks": self.landmarks,
            "walls": [
                {"start": list(w.start), "end": list(w.end),
                 "landmark": w.landmark if self.landmarks else None}
                for w in self.walls
            ],
            "start_regions": [[list(p) for p in region] for region in self.start_regions],
            "test_starts": [{"x": x, "y": y, "theta": t} for x, y, t in self.test_starts],
        }
        if self.goal is not None:
            doc["goal"] = [list(p) for p in self.goal]
        return doc


def fitted_bounds(draft: Draft) -> Bounds:
    """Everything plus :data:`BOUNDS_MARGIN`, rounded out to 0.5 m; the default canvas when
    the draft is empty."""
    points = draft.points()
    if not points:
        return DEFAULT_CANVAS
    xs, ys = [p[0] for p in points], [p[1] for p in points]

    def down(v: float) -> float:
        return math.floor((v - BOUNDS_MARGIN) * 2) / 2

    def up(v: float) -> float:
        return math.ceil((v + BOUNDS_MARGIN) * 2) / 2

    return down(min(xs)), down(min(ys)), up(max(xs)), up(max(ys))


def draft_of_world(world: World, name: str | None = None) -> Draft:
    """A draft holding ``world`` (renamed to ``name`` if given); walls without a landmark id
    get unique ones (kept in the draft, written as null while landmarks are off)."""
    used = {w.landmark for w in world.walls if w.landmark is not None}
    free = (i for i in range(MAX_WALLS + len(used) + 1) if i not in used)
    walls = tuple(
        EditWall(w.start, w.end,
                 w.landmark if w.landmark is not None and world.landmarks else next(free))
        for w in world.walls
    )
    b = world.bounds
    return Draft(
        name=world.name if name is None else name,
        description=world.description,
        landmarks=world.landmarks,
        walls=walls,
        goal=tuple(world.goal),
        start_regions=tuple(tuple(region) for region in world.start_regions),
        test_starts=tuple((p.x, p.y, p.theta) for p in world.test_starts),
        fixed_bounds=(b.xmin, b.ymin, b.xmax, b.ymax),
    )


def copy_name(name: str) -> str:
    """The name a copy of world ``name`` starts with (``office`` -> ``office-copy``)."""
    return f"{name[:59]}-copy"


def draft_problems(draft: Draft) -> list[EditorProblem]:
    """The validator's problems of ``draft`` with their causes (empty: it can be saved)."""
    return world_problems(draft.document(), draft.source)
