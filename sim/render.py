"""A picture of a world: walls coloured by landmark, goal, start regions, test starts, scale bar.

Uses matplotlib's object API on the Agg canvas (no pyplot, no global state). Files are written
atomically: to a temporary file in the same folder, flushed to disk, then renamed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as PolygonPatch

from sim.atomic import atomic_write
from sim.world import World

GOAL_COLOUR = "#2ca02c"
START_COLOUR = "#6baed6"
NO_LANDMARK_COLOUR = "#555555"
TRAJECTORY_COLOUR = "#d62728"


def render_world(
    world: World,
    out: Path | None = None,
    *,
    ax: Axes | None = None,
    trajectories: Sequence[np.ndarray] | None = None,
    title: str | None = None,
) -> Figure:
    """Draw ``world`` on ``ax`` (or a new figure) and write it to ``out`` (.png or .svg).

    ``trajectories`` are (k, 2+) arrays of robot positions in metres, drawn as lines.
    Returns the figure drawn on.
    """
    if ax is None:
        width, height = _extent(world)
        scale = 9.0 / max(width, height)
        figure = Figure(figsize=(max(3.0, width * scale + 1.0), max(3.0, height * scale + 1.2)))
        FigureCanvasAgg(figure)
        ax = figure.add_subplot()
    else:
        figure = ax.get_figure()  # type: ignore[assignment]
    _draw_regions(ax, world)
    _draw_walls(ax, world)
    _draw_test_starts(ax, world)
    for path in trajectories or ():
        points = np.asarray(path, dtype=np.float64)
        ax.plot(points[:, 0], points[:, 1], color=TRAJECTORY_COLOUR, linewidth=1.0, alpha=0.8)
    _draw_scale_bar(ax, world)
    _frame(ax, world, title)
    if out is not None:
        save_figure(figure, Path(out))
    return figure


def _extent(world: World) -> tuple[float, float]:
    b = world.bounds
    return b.xmax - b.xmin, b.ymax - b.ymin


def _draw_regions(ax: Axes, world: World) -> None:
    for region in world.start_regions:
        ax.add_patch(
            PolygonPatch(
                np.asarray(region),
                closed=True,
                facecolor=START_COLOUR,
                edgecolor="none",
                alpha=0.25,
                zorder=1,
            )
        )
    ax.add_patch(
        PolygonPatch(
            np.asarray(world.goal),
            closed=True,
            facecolor=GOAL_COLOUR,
            edgecolor=GOAL_COLOUR,
            alpha=0.45,
            zorder=2,
            label="goal",
        )
    )


def _draw_walls(ax: Axes, world: World) -> None:
    segments = np.array([[w.start, w.end] for w in world.walls], dtype=np.float64)
    if world.landmarks:
        palette = _tab20()
        colours = [palette[(w.landmark or 0) % len(palette)] for w in world.walls]
    else:
        colours = [to_rgba(NO_LANDMARK_COLOUR)] * len(world.walls)
    ax.add_collection(
        LineCollection(list(segments), colors=colours, linewidths=2.5, capstyle="round", zorder=3)
    )


def _tab20() -> list[tuple[float, float, float, float]]:
    from matplotlib import colormaps

    cmap = colormaps["tab20"]
    return [cmap(i) for i in range(20)]


def _draw_test_starts(ax: Axes, world: World) -> None:
    if not world.test_starts:
        return
    x = np.array([p.x for p in world.test_starts])
    y = np.array([p.y for p in world.test_starts])
    theta = np.array([p.theta for p in world.test_starts])
    length = 0.02 * max(_extent(world))
    ax.quiver(
        x,
        y,
        np.cos(theta) * length,
        np.sin(theta) * length,
        angles="xy",
        scale_units="xy",
        scale=1.0,
        width=0.003,
        color="#333333",
        zorder=4,
    )


def _draw_scale_bar(ax: Axes, world: World) -> None:
    b = world.bounds
    length = 5.0 if max(_extent(world)) > 20 else 1.0
    margin = 0.03 * max(_extent(world))
    x0, y0 = b.xmin, b.ymin - 2.0 * margin
    ax.plot([x0, x0 + length], [y0, y0], color="black", linewidth=3, solid_capstyle="butt")
    ax.text(x0 + length / 2, y0 - 0.6 * margin, f"{length:g} m", ha="center", va="top", fontsize=9)


def _frame(ax: Axes, world: World, title: str | None) -> None:
    b = world.bounds
    margin = 0.03 * max(_extent(world))
    ax.set_xlim(b.xmin - margin, b.xmax + margin)
    ax.set_ylim(b.ymin - 5.0 * margin, b.ymax + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    landmarks = f"{len(world.walls)} landmarks" if world.landmarks else "no landmarks"
    ax.set_title(title or f"{world.name}: {len(world.walls)} walls, {landmarks}")
    ax.grid(True, linewidth=0.3, alpha=0.5)
    ax.tick_params(labelsize=8)


def save_figure(figure: Figure, out: Path) -> None:
    """Write ``figure`` to ``out`` (format from the suffix: .png or .svg) atomically."""
    suffix = out.suffix.lower()
    if suffix not in (".png", ".svg"):
        raise ValueError(f"expected an output file ending in .png or .svg, found {out.name!r}")
    atomic_write(out, lambda file: figure.savefig(
        file,
        format=suffix[1:],
        dpi=110,
        bbox_inches="tight",
        metadata={"Software": None} if suffix == ".png" else {"Date": None},
    ))
