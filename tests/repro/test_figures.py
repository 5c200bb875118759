"""Figures are files in the repository: regenerating an unchanged one must not change it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from repro.experiments.figures import band, pyplot, save_both


def _figure() -> object:
    plt = pyplot()
    figure, ax = plt.subplots(figsize=(3, 2))
    x = np.arange(5.0)
    band(ax, x, [x, x + 1.0], "a band", "tab:blue")
    ax.legend()
    return figure


def test_the_same_figure_gives_the_same_files(tmp_path: Path) -> None:
    first = save_both(_figure(), tmp_path / "one" / "curve")
    again = save_both(_figure(), tmp_path / "two" / "curve")
    for a, b in zip(first, again, strict=True):
        assert a.suffix == b.suffix and a.read_bytes() == b.read_bytes(), a.name
    assert {p.suffix for p in first} == {".png", ".svg"}
