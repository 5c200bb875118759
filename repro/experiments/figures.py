"""Figure helpers the experiments share: PNG + SVG files, seed bands, learning curves.

Over seeds every figure shows the mean and, as a band, the **min-max range**; learning curves
are first smoothed per seed by a moving mean over 10 test blocks (1,000 episodes at full scale).
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from repro.data import SMOOTH_BLOCKS, series_runs, smooth
from repro.plans import Plan
from sim.atomic import atomic_write_bytes


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_both(figure: Any, stem: Path) -> list[Path]:
    """Write ``stem``.png and ``stem``.svg atomically; returns the paths. The same figure
    gives the same bytes (no dates; the SVG's element ids salted by the name, not random), so
    regenerating unchanged results changes no file."""
    import matplotlib

    paths = []
    for suffix in (".png", ".svg"):
        buffer = io.BytesIO()
        metadata = {"Software": None} if suffix == ".png" else {"Date": None}
        with matplotlib.rc_context({"svg.hashsalt": stem.name}):
            figure.savefig(buffer, format=suffix[1:], dpi=110, metadata=metadata)
        path = stem.with_suffix(suffix)
        atomic_write_bytes(path, buffer.getvalue())
        paths.append(path)
    pyplot().close(figure)
    return paths


def band(ax: Any, x: np.ndarray, rows: list[np.ndarray], label: str, colour: str) -> None:
    """The mean of ``rows`` as a line, their min-max as a band."""
    size = min(r.size for r in rows)
    data = np.stack([r[:size] for r in rows])
    ax.plot(x[:size], data.mean(axis=0), color=colour, lw=1.6, label=label)
    if data.shape[0] > 1:
        ax.fill_between(x[:size], data.min(axis=0), data.max(axis=0), color=colour, alpha=0.2,
                        lw=0)


def rate_axes(axes: Any, xlabel: str) -> None:
    """Test success and test collisions on the two axes of a learning-curve figure."""
    for ax, name in zip(axes, ("test success", "test collisions"), strict=True):
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)


def plot_learning(plan: Plan, seeds: list[int], out: Path, labels: list[str] | None = None,
                  xlabel: str = "training episodes", note: str = "") -> tuple[Any, Any]:
    """Success and collisions of the series ``labels`` (default: all), mean and band."""
    plt = pyplot()
    figure, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharex=True)
    for i, label in enumerate(labels or [s.label for s in plan.series]):
        runs = series_runs(plan, label, seeds, out)
        if not runs:
            continue
        for ax, rows in ((axes[0], [smooth(r.success) for r in runs]),
                         (axes[1], [smooth(r.collision) for r in runs])):
            band(ax, runs[0].episodes, rows, label, f"C{i}")
    rate_axes(axes, xlabel)
    axes[0].legend(fontsize=8, loc="lower right")
    figure.suptitle(f"{plan.title}\nmean over {len(seeds)} seed(s), band: min-max over seeds, "
                    f"moving mean of {SMOOTH_BLOCKS} test blocks{note}", fontsize=10)
    return figure, axes


def learning_curves(plan: Plan, seeds: list[int], out: Path, folder: Path) -> list[Path]:
    """``<name>-curves.{png,svg}``: the learning curves of every series."""
    figure, _ = plot_learning(plan, seeds, out)
    figure.tight_layout()
    return save_both(figure, folder / f"{plan.name}-curves")
