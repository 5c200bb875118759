"""The reference behind the web app's learning curves (issue 30, item 4): the package data
equals what docs/results gives, a session's setting finds the band of its own reading and
noise (and none for a noise nobody measured), and the band's numbers are the CSVs'."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import viser

from app.reference_curves import (
    DATA_FILE,
    FIG5,
    FIG6,
    Setting,
    measured,
    paper_level,
    reference_for,
)
from app.reference_data import RESULTS, build, dumps
from app.web.session.livecurve import CurvePlot

PACKAGE_DATA = Path(__file__).resolve().parents[2] / "app" / DATA_FILE


def _rows(reading: str, experiment: str, series: str) -> list[dict[str, str]]:
    path = RESULTS / reading / experiment / f"{experiment}-runs.csv"
    with open(path, newline="") as f:
        return [row for row in csv.DictReader(f) if row["series"] == series]


def test_the_package_data_is_what_docs_results_give() -> None:
    """Regenerate with ``python -m app.reference_data`` when docs/results change."""
    assert PACKAGE_DATA.read_text(encoding="utf-8") == dumps(build())
    assert len(json.loads(PACKAGE_DATA.read_text())["bands"]) == len(measured()) == 22


@pytest.mark.parametrize(("setting", "reading", "label", "curve"), [
    (Setting("calibrated", "office", None), "calibrated", "perfect lines", True),
    (Setting("calibrated", "office", 20), "calibrated", "rho = 20", True),
    (Setting("first-guess", "office", 20), "first-guess", "rho = 20", True),
    (Setting("calibrated", "office", 20, prolongation=0.05), "calibrated",
     "rho = 20, prolongation 5 cm", True),  # every run's curves are kept now
    (Setting("first-guess", "office", None, sigma=0.6), "first-guess", "sigma = 60 %", True),
])
def test_a_setting_finds_the_band_of_its_reading_and_noise(
        setting: Setting, reading: str, label: str, curve: bool) -> None:
    reference = reference_for(setting)
    assert reference.band is not None
    assert (reference.band.reading, reference.band.label) == (reading, label)
    assert (reference.curve is not None) is curve
    assert ("Blue band" in reference.note) is curve
    assert ("their curves are not kept, so no band" in reference.note) is not curve


def test_a_noise_nobody_measured_has_no_band_and_says_so() -> None:
    reference = reference_for(Setting("calibrated", "office", 7))
    assert reference.band is None and reference.curve is None
    assert reference.note.startswith("No 5-seed reference for rho = 7 under calibrated "
                                     "(measured: perfect lines; rho = 1, 10, 20;")
    assert reference.paper is FIG5  # "up to rho = 20 ... 95%"
    beyond = reference_for(Setting("calibrated", "office", 30))
    assert beyond.band is None and beyond.paper is None
    assert beyond.note.endswith("). The paper states no number for this noise.")
    elsewhere = reference_for(Setting("calibrated", "floor", None))
    assert (elsewhere.band, elsewhere.paper) == (None, None)
    assert elsewhere.note == ("No reference for world floor: the paper and our 5 seeds "
                              "learned in office.")


def test_the_papers_levels_are_those_it_states() -> None:
    assert paper_level(Setting("calibrated", "office", 20, prolongation=0.05)) is FIG5
    assert paper_level(Setting("calibrated", "office", None, sigma=0.6)) is FIG6
    assert FIG6.success == pytest.approx(2 / 3)
    assert paper_level(Setting("calibrated", "office", None, sigma=0.85)) is None


def test_another_learner_gets_the_band_with_a_word_on_the_difference() -> None:
    reference = reference_for(Setting("calibrated", "office", None, variant="split",
                                      grlpr=False))
    assert reference.curve is not None
    assert "(they used GRLPR, variant eq1; this learner does not)" in reference.note
    without = reference.without_band("this table learned before the curve began (x)")
    assert without.band is None and without.paper is FIG5
    assert without.note.startswith("No 5-seed band: this table learned before")


@pytest.mark.parametrize(("reading", "series", "rho"), [
    ("calibrated", "rho = 10", 10), ("first-guess", "rho = 20", 20)])
def test_the_band_ends_at_the_runs_csvs_min_and_max(reading: str, series: str,
                                                    rho: int) -> None:
    """The last test block's moving mean is the CSV's final success (the last 10 blocks)."""
    finals = [float(row["final_success_rate"]) for row in _rows(reading, "fig5", series)]
    band = reference_for(Setting(reading, "office", rho)).band
    assert band is not None and len(finals) == band.seeds == 5
    assert band.final_success == pytest.approx((min(finals), np.mean(finals), max(finals)))
    if band.has_curve:
        low, mean, high = band.at(np.array([40_000.0]))
        assert (low[0], mean[0], high[0]) == pytest.approx(band.final_success)


def test_a_checkpoint_of_the_band_is_min_and_max_over_the_seeds_curves() -> None:
    """At 5,000 episodes, from the calibration finals' curves.csv by hand: the mean of each
    seed's test blocks 4,100..5,000, then min and max over the five seeds."""
    with open(RESULTS / "calibration" / "jobs.csv", newline="") as f:
        keys = [row["key"] for row in csv.DictReader(f) if row["reading"] == "random-05"
                and row["rung"] == "finals" and row["kind"] == "fig5" and row["rho"] == "10"]
    seeds = []
    for key in keys:
        with open(RESULTS / "calibration" / "jobs" / key / "curves.csv", newline="") as f:
            rows = [r for r in csv.DictReader(f) if 4_100 <= int(r["episode"]) <= 5_000]
        assert len(rows) == 10
        seeds.append(sum(float(r["success_rate"]) for r in rows) / 10)
    band = reference_for(Setting("calibrated", "office", 10)).band
    assert band is not None and len(seeds) == 5
    low, mean, high = band.at(np.array([5_000.0]))
    assert (low[0], mean[0], high[0]) == pytest.approx((min(seeds), np.mean(seeds),
                                                         max(seeds)), abs=1e-6)


def test_the_band_is_interpolated_between_blocks_and_absent_outside_them() -> None:
    band = reference_for(Setting("calibrated", "office", None)).band
    assert band is not None and band.episodes[0] == 100 and band.episodes[-1] == 40_000
    low, mean, _ = band.at(np.array([50.0, 100.0, 150.0, 200.0, 40_100.0]))
    assert np.isnan(low[[0, 4]]).all() and np.isnan(mean[[0, 4]]).all()
    assert mean[2] == pytest.approx((mean[1] + mean[3]) / 2)


@pytest.fixture
def gui() -> Iterator[viser.GuiApi]:
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server.gui
    server.stop()


def _shown(plot: CurvePlot) -> list[bool]:
    return [bool(s.get("show", True)) for s in plot.handle.series]


def test_the_switch_shows_and_hides_the_reference_series(gui: viser.GuiApi) -> None:
    plot = CurvePlot(gui, title="t", labels=("goal", "collision"))
    x = np.array([100.0, 200.0, 300.0])
    plot.draw(x, x / 400, 1 - x / 400, reference_for(Setting("calibrated", "office", None)),
              "Green: this curve.")
    # episodes, min, mean, max, paper, goal, collision: the reference at every point
    assert _shown(plot) == [True] * 7
    assert [int(np.isfinite(a).sum()) for a in plot.handle.data] == [3] * 7
    assert plot.note.content.startswith("Green: this curve. Blue band: our 5 seeds")
    setattr(plot.switch.checkbox, "value", False)  # noqa: B010 (fires on_update, as a click)
    deadline = time.monotonic() + 5
    while _shown(plot)[1] and time.monotonic() < deadline:
        time.sleep(0.01)
    assert _shown(plot) == [True, False, False, False, False, True, True]
    assert not plot.note.visible
    setattr(plot.switch.checkbox, "value", True)  # noqa: B010
    plot.draw(x, x / 400, 1 - x / 400, reference_for(Setting("calibrated", "office", 7)),
              "Green: this curve.")
    assert _shown(plot) == [True, False, False, False, True, True, True]  # the paper only
    assert "No 5-seed reference for rho = 7" in plot.note.content
