"""The web app's view of a world: the ``sim.world.World`` plus the arrays the scene draws.

Worlds come from :mod:`sim.loading`. While the shipped ``worlds/office.json`` is not in the
tree yet, a small built-in room stands in for ``office`` (:attr:`WorldView.source` says
``placeholder``); it goes through the same parser and validation as any world file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from app.storage import Storage
from sim.arrays import WorldArrays, world_arrays
from sim.loading import WorldError, list_worlds, load_world, parse_world, resolve_world_path
from sim.world import World

REPO_ROOT = Path(__file__).resolve().parents[3]
PLACEHOLDER = "placeholder"

_PLACEHOLDER_OFFICE: dict[str, Any] = {
    "schema_version": 1,
    "name": "office",
    "description": "Built-in placeholder room, used until worlds/office.json exists.",
    "bounds": {"xmin": 0, "ymin": 0, "xmax": 14, "ymax": 10},
    "landmarks": True,
    "walls": [
        {"start": [0, 0], "end": [14, 0], "landmark": 0},
        {"start": [14, 0], "end": [14, 10], "landmark": 1},
        {"start": [14, 10], "end": [8, 10], "landmark": 2},
        {"start": [6, 10], "end": [0, 10], "landmark": 3},
        {"start": [0, 10], "end": [0, 0], "landmark": 4},
        {"start": [0, 4], "end": [6, 4], "landmark": 5},
        {"start": [8, 4], "end": [14, 4], "landmark": 6},
        {"start": [6, 6], "end": [6, 10], "landmark": 7},
        {"start": [8, 6], "end": [8, 10], "landmark": 8},
    ],
    "goal": [[6, 8.5], [8, 8.5], [8, 10], [6, 10]],
    "start_regions": [[[0.5, 0.5], [13.5, 0.5], [13.5, 3.5], [0.5, 3.5]]],
    "test_starts": [{"x": 1.0, "y": 2.0, "theta": 0.0}],
}


@dataclass(frozen=True)
class WorldView:
    """A loaded world and its kernel arrays (metres, radians)."""

    world: World
    arrays: WorldArrays
    source: str  # the file it came from, or "placeholder"

    @property
    def name(self) -> str:
        return self.world.name

    @property
    def source_name(self) -> str:
        """The file's name without its folder (what the API shows), or "placeholder"."""
        return self.source if self.source == PLACEHOLDER else Path(self.source).name

    @property
    def start_regions(self) -> tuple[np.ndarray, ...]:
        offsets = self.arrays.start_offsets
        vertices = self.arrays.start_vertices
        return tuple(vertices[offsets[j] : offsets[j + 1]] for j in range(len(offsets) - 1))


def list_world_names() -> list[str]:
    """Names of the shipped worlds, plus ``office`` while only its placeholder exists."""
    return sorted({*list_worlds(), "office"})


def all_world_names(storage: Storage) -> list[str]:
    """The shipped worlds and the user's (``DATA_DIR/worlds``), for the world dropdowns."""
    try:
        user = [entry.name for entry in storage.list_worlds()]
    except OSError:
        user = []
    return sorted(set(user) | set(list_world_names()))


def load_world_view(name_or_path: str) -> WorldView:
    """Load a shipped world by name or a world file; bad input raises ``WorldError``."""
    path = resolve_world_path(name_or_path)
    if name_or_path == "office" and not path.is_file():
        world = placeholder_office()
        return WorldView(world=world, arrays=world_arrays(world), source=PLACEHOLDER)
    world = load_world(name_or_path)
    return WorldView(world=world, arrays=world_arrays(world), source=str(path))


def placeholder_office() -> World:
    return parse_world(json.dumps(_PLACEHOLDER_OFFICE).encode(), PLACEHOLDER)


__all__ = ["WorldError", "WorldView", "list_world_names", "load_world_view"]
