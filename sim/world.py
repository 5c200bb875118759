"""The world model: walls, bounds, goal, start regions and test starts (JSON in ``worlds/``).

Units are metres and radians throughout. A :class:`World` checked here is well-formed (types,
limits, landmark ids); :mod:`sim.validate` adds the geometric checks (inside the bounds, goal
reachable, ...), and :func:`sim.loading.load_world` runs both.

``python -m sim.world`` rewrites ``sim/world.schema.json`` from this model.
"""

from __future__ import annotations

import json
import math
import sys
import unicodedata
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

MAX_COORDINATE = 1000.0
"""Largest absolute coordinate, m."""
MAX_WALLS = 5000
MAX_POLYGON_VERTICES = 1000
MAX_START_REGIONS = 100
MAX_TEST_STARTS = 1000
NAME_PATTERN = r"^[a-z0-9][a-z0-9_-]{0,63}$"

SCHEMA_PATH = Path(__file__).resolve().parent / "world.schema.json"
"""The schema file, beside the model it is made from (not among the worlds: ``rlpr-lab world
validate worlds/*.json`` checks world files only)."""

Coordinate = Annotated[
    float,
    Field(
        ge=-MAX_COORDINATE,
        le=MAX_COORDINATE,
        description=f"A coordinate in metres, within +-{MAX_COORDINATE:g} m.",
    ),
]
Point = tuple[Coordinate, Coordinate]
"""``[x, y]`` in metres."""
Polygon = Annotated[
    list[Point],
    Field(
        min_length=3,
        max_length=MAX_POLYGON_VERTICES,
        description="A simple polygon as a list of [x, y] vertices in metres (3 to "
        f"{MAX_POLYGON_VERTICES}); the closing edge back to the first vertex is implied.",
    ),
]


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a world: where, what was expected there, and what was found."""

    location: str
    expected: str
    found: str

    def __str__(self) -> str:
        where = f"{self.location}: " if self.location else ""
        return f"{where}expected {self.expected}, found {self.found}"


class ProblemsError(ValueError):
    """Raised inside model validators so the loader can report each problem's own location."""

    def __init__(self, problems: list[Problem]) -> None:
        super().__init__("; ".join(str(p) for p in problems))
        self.problems = problems


_STRICT = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True, frozen=True)


class Bounds(BaseModel):
    """The axis-aligned rectangle that contains everything in the world, metres."""

    model_config = _STRICT

    xmin: Coordinate = Field(description="Left edge, m.")
    ymin: Coordinate = Field(description="Bottom edge, m.")
    xmax: Coordinate = Field(description="Right edge, m; greater than xmin.")
    ymax: Coordinate = Field(description="Top edge, m; greater than ymin.")

    @model_validator(mode="after")
    def _ordered(self) -> Bounds:
        problems = []
        if not self.xmin < self.xmax:
            problems.append(Problem("xmax", "xmax > xmin", f"{self.xmax:g} <= {self.xmin:g}"))
        if not self.ymin < self.ymax:
            problems.append(Problem("ymax", "ymax > ymin", f"{self.ymax:g} <= {self.ymin:g}"))
        if problems:
            raise ProblemsError(problems)
        return self


class Wall(BaseModel):
    """A wall: a straight line segment the robot must not touch, seen by the sensors."""

    model_config = _STRICT

    start: Point = Field(description="First end point [x, y], m.")
    end: Point = Field(description="Second end point [x, y], m; at least 1e-6 m from start.")
    landmark: Annotated[int, Field(ge=0, le=2**31 - 1)] | None = Field(
        default=None,
        description="Landmark id the landmark scans report for this wall: unique per wall, "
        ">= 0, when the world has landmarks; null when it has none.",
    )


class Pose(BaseModel):
    """A robot pose: centre position and heading."""

    model_config = _STRICT

    x: Coordinate = Field(description="Centre x, m.")
    y: Coordinate = Field(description="Centre y, m.")
    theta: float = Field(
        ge=-2 * math.pi,
        le=2 * math.pi,
        description="Heading, radians, counter-clockwise from +x, within [-2 pi, 2 pi].",
    )


BIDI_CONTROLS = frozenset("\u061c\u200e\u200f\u202a\u202b\u202c\u202d\u202e"
                          "\u2066\u2067\u2068\u2069")
"""Characters that change the direction text is shown in."""


class World(BaseModel):
    """A 2D office world for the robot (units: metres, radians)."""

    model_config = _STRICT

    schema_version: Literal[1] = Field(description="Version of this format; always 1.")
    name: str = Field(
        pattern=NAME_PATTERN,
        description="Short identifier: lower-case letters, digits, '-' and '_', at most 64 "
        "characters (a shipped world is found by this name).",
    )
    description: str = Field(
        default="", max_length=2000, description="What this world is for, in prose."
    )
    bounds: Bounds = Field(description="Rectangle containing every wall, goal and start, m.")
    landmarks: bool = Field(
        description="True when every wall carries a unique landmark id; false when the world "
        "offers no landmark information (every scan reports none, every landmark is null)."
    )
    walls: list[Wall] = Field(
        min_length=1, max_length=MAX_WALLS, description=f"The walls, 1 to {MAX_WALLS}."
    )
    goal: Polygon = Field(
        description="Goal region: a polygon of [x, y] vertices, m; the episode succeeds when "
        "the robot centre enters it."
    )
    start_regions: list[Polygon] = Field(
        min_length=1,
        max_length=MAX_START_REGIONS,
        description="Polygons (vertices in m) where random episode starts are drawn, in "
        f"proportion to their area; 1 to {MAX_START_REGIONS}.",
    )
    test_starts: list[Pose] = Field(
        default_factory=list,
        max_length=MAX_TEST_STARTS,
        description=f"Fixed start poses of the test runs (m, radians); 0 to {MAX_TEST_STARTS}.",
    )

    @field_validator("description")
    @classmethod
    def _printable(cls, text: str) -> str:
        """Prose: line breaks and tabs, but no other control character (a NUL, an escape
        sequence) and no bidirectional override, which reverses how the text after it shows
        in the panel and in a terminal."""
        for char in text:
            if char in "\n\t":
                continue
            if unicodedata.category(char) in ("Cc", "Cs") or char in BIDI_CONTROLS:
                raise ValueError(f"expected printable text, found the control character "
                                 f"U+{ord(char):04X}")
        return text

    @model_validator(mode="after")
    def _landmark_ids(self) -> World:
        problems = landmark_problems(self)
        if problems:
            raise ProblemsError(problems)
        return self


def landmark_problems(world: World, limit: int = 20) -> list[Problem]:
    """Why the walls' landmark ids do not fit ``world.landmarks`` (empty when they do)."""
    problems: list[Problem] = []
    seen: dict[int, int] = {}
    for index, wall in enumerate(world.walls):
        where = f"walls[{index}].landmark"
        if not world.landmarks:
            if wall.landmark is not None:
                problems.append(
                    Problem(where, "null (the world declares landmarks: false)", str(wall.landmark))
                )
        elif wall.landmark is None:
            problems.append(Problem(where, "a landmark id >= 0 (landmarks: true)", "null"))
        elif wall.landmark in seen:
            problems.append(
                Problem(
                    where,
                    "an id no other wall has",
                    f"{wall.landmark}, as in walls[{seen[wall.landmark]}]",
                )
            )
        else:
            seen[wall.landmark] = index
        if len(problems) >= limit:
            break
    return problems


def world_schema_text() -> str:
    """The JSON schema of :class:`World`, as written to ``sim/world.schema.json``."""
    schema = World.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = "https://rlpr-lab.invalid/sim/world.schema.json"
    return json.dumps(schema, indent=2, sort_keys=True) + "\n"


def write_schema(path: Path = SCHEMA_PATH) -> None:
    """(Re)write the committed JSON schema."""
    path.write_text(world_schema_text(), encoding="utf-8")


if __name__ == "__main__":
    write_schema(Path(sys.argv[1]) if len(sys.argv) > 1 else SCHEMA_PATH)
    print(f"wrote {sys.argv[1] if len(sys.argv) > 1 else SCHEMA_PATH}")
