"""The problems of an edited world, each mapped to what it is about (for the editor to show).

The validator is :func:`sim.loading.parse_world`, the code of ``rlpr-lab world validate``, so
the messages are the CLI's. A problem's location says its cause: ``walls[3].end[0]`` -> wall
3, ``goal`` -> the goal, ``start_regions[1]`` -> start region 1; walls named in what was found
(``it crosses walls[4]``) are related to it. :class:`Highlights` is what to draw in red.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any, Literal

from sim.loading import WorldError, parse_world
from sim.world import Problem

CauseKind = Literal["wall", "walls", "goal", "start_region", "start_regions", "test_start",
                    "name", "description", "bounds", "landmarks", "world"]


@dataclass(frozen=True)
class Cause:
    """What a problem is about: one wall, the goal, one start region, a field, the world."""

    kind: CauseKind
    index: int | None = None

    @property
    def label(self) -> str:
        names = {"wall": "wall", "start_region": "start region", "test_start": "test start",
                 "start_regions": "start regions", "bounds": "bounds"}
        text = names.get(self.kind, self.kind)
        return text if self.index is None else f"{text} {self.index}"


_CAUSES: tuple[tuple[str, CauseKind, CauseKind], ...] = (
    ("walls", "wall", "walls"),
    ("start_regions", "start_region", "start_regions"),
    ("test_starts", "test_start", "world"),
)


def cause_of(location: str) -> Cause:
    """``walls[3].end[0]`` -> wall 3; ``goal[2]`` -> the goal; ``start_regions[1]`` -> start
    region 1; ``name`` -> the name field; anything else -> the world."""
    for key, one, many in _CAUSES:
        if location == key or location.startswith((f"{key}[", f"{key}.")):
            match = re.match(rf"{key}\[(\d+)\]", location)
            return Cause(one, int(match.group(1))) if match else Cause(many)
    head = re.split(r"[.\[]", location, maxsplit=1)[0]
    if head in ("goal", "name", "description", "bounds", "landmarks"):
        return Cause(head)  # type: ignore[arg-type]  # one of the literal kinds
    return Cause("world")


@dataclass(frozen=True)
class EditorProblem:
    """One problem of the validator, the thing it is about and other walls it names."""

    problem: Problem
    cause: Cause
    related_walls: tuple[int, ...] = ()

    def __str__(self) -> str:
        label = self.cause.label  # "name: name: ..." said the field twice
        return str(self.problem) if self.problem.location == label else f"{label}: {self.problem}"


@dataclass(frozen=True)
class Highlights:
    """What to draw in red."""

    walls: frozenset[int] = frozenset()
    goal: bool = False
    start_regions: frozenset[int] = frozenset()
    test_starts: frozenset[int] = frozenset()


def world_problems(document: dict[str, Any], source: str) -> list[EditorProblem]:
    """Validate a world JSON document exactly as ``rlpr-lab world validate`` would its file
    (``source`` names it), each problem with its cause."""
    try:
        parse_world(json.dumps(document).encode(), source)
    except WorldError as error:
        return [
            EditorProblem(p, cause_of(p.location),
                          tuple(int(i) for i in re.findall(r"walls\[(\d+)\]", p.found)))
            for p in error.problems
        ]
    return []


def highlights(problems: list[EditorProblem]) -> Highlights:
    walls: set[int] = set()
    starts: set[int] = set()
    tests: set[int] = set()
    goal = False
    for item in problems:
        cause = item.cause
        walls.update(item.related_walls)
        if cause.kind == "wall" and cause.index is not None:
            walls.add(cause.index)
        elif cause.kind == "start_region" and cause.index is not None:
            starts.add(cause.index)
        elif cause.kind == "test_start" and cause.index is not None:
            tests.add(cause.index)
        goal = goal or cause.kind == "goal"
    return Highlights(frozenset(walls), goal, frozenset(starts), frozenset(tests))
