"""Trajectories of an evaluation: a JSON file and a picture over the world (Figs. 7 and 8).

JSON: ``{"world": name, "policy": label, "mode": "goal"|"wander", "runs": [{"poses":
[[x, y, theta], ...], "status": "goal"|"collision"|"timeout"|"survived", "steps": n}, ...]}``;
poses in metres and radians, rounded to 0.1 mm / 1e-4 rad, the start first and, for a
collision, the pose where the robot touched the wall last. The picture is the world of
``sim.render.render_world`` with every run's path, start points and collision points.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from rlpr.evaluation import Evaluation
from sim.atomic import atomic_write_bytes
from sim.render import render_world, save_figure
from sim.world import World

COLLISION_MARK = "#000000"
START_MARK = "#1f77b4"


def trajectories_data(evaluation: Evaluation, world: World, policy: str) -> dict[str, Any]:
    """The JSON object described in the module docstring."""
    runs = [
        {"poses": np.round(evaluation.run_poses(i), 4).tolist(), "status": status,
         "steps": int(evaluation.record.steps[i])}
        for i, status in enumerate(evaluation.status_names())
    ]
    return {"world": world.name, "policy": policy, "mode": evaluation.config.mode, "runs": runs}


def save_trajectories_json(path: Path, evaluation: Evaluation, world: World, policy: str) -> None:
    """Write :func:`trajectories_data` to ``path`` atomically."""
    text = json.dumps(trajectories_data(evaluation, world, policy), separators=(",", ":"))
    atomic_write_bytes(Path(path), (text + "\n").encode())


def plot_trajectories(path: Path, evaluation: Evaluation, world: World,
                      title: str | None = None) -> None:
    """The world with the paths of all runs, starts (dots) and collisions (crosses); .png/.svg."""
    paths = [evaluation.run_poses(i)[:, :2] for i in range(evaluation.record.steps.shape[0])]
    figure = render_world(world, trajectories=paths, title=title)
    ax = figure.axes[0]
    starts = np.array([p[0] for p in paths])
    ax.scatter(starts[:, 0], starts[:, 1], s=10, color=START_MARK, zorder=5, label="start")
    hits = np.array([p[-1] for p, s in zip(paths, evaluation.status_names(), strict=True)
                     if s == "collision"]).reshape(-1, 2)
    if hits.shape[0]:
        ax.scatter(hits[:, 0], hits[:, 1], s=40, marker="x", color=COLLISION_MARK,
                   linewidths=1.5, zorder=6, label=f"collision ({hits.shape[0]})")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    save_figure(figure, Path(path))
