"""The data behind the web app's reference curves (:mod:`app.reference_curves`), made from
what the reproduction measured and committed in ``docs/results``.

For every setting of Figs. 5 and 6 (the experiments ``fig5``, ``fig5-prolong`` and ``fig6``)
under every reading: the five seeds' final test success and collisions (their runs CSV:
the mean of the last 10 test blocks) and, where the runs' curves are kept, their test success
per test block as the figures draw it: each seed's moving mean over 10 blocks, then the min,
mean and max over seeds.

Why a generated file: the web app must not parse CSVs per tab, nor need ``docs/`` (a wheel
has no ``docs/``). ``python -m app.reference_data`` writes ``app/reference_curves.json``
(package data, ~310 kB); a test rebuilds it from ``docs/results`` and compares.

Where the curves come from: a run folder's ``curves.csv`` committed under
``docs/results/runs/<key>/`` (every run of Figs. 5 and 6 under both readings, since
2026-12-25), else the calibration study's finals' curves
(``docs/results/calibration/jobs/<key>/curves.csv``; the calibrated reading is its winner, so
the calibrated Fig. 5 runs at perfect lines, rho = 10 and rho = 20 *are* its finals: same
reading, same settings, same seed, and the same three summary numbers, checked here). Each
curve's last moving mean must equal the runs CSV's final success. A setting without kept
curves (a reading added later, until its runs are kept) gets its final numbers only, and
the web app says so instead of drawing a band.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from repro.calibration.study_job import SOURCE_WORLD as CALIBRATION_WORLD
from repro.configs import RunConfig
from repro.data import SMOOTH_BLOCKS, Stat, smooth
from repro.experiments.fig5 import fig5_plan, prolong_plan
from repro.experiments.fig6 import fig6_plan
from repro.plans import FULL, Setup
from rlpr.readings import READINGS
from rlpr.runs import read_curves

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
"""The committed results of ``rlpr-lab reproduce all --seeds 5`` (in the repository)."""
DATA_FILE = Path(__file__).with_name("reference_curves.json")
PLANS = (fig5_plan, prolong_plan, fig6_plan)
SUMMARY = ("final_success_rate", "final_collision_rate", "mean_success_over_training")
"""What a runs CSV row and a calibration job must both say for them to be one run."""
DIGITS = 6  # test rates are multiples of 1/32; means of 10 blocks of 5 seeds fit in 6 digits


def _rounded(values: np.ndarray) -> list[float]:
    return [round(float(v), DIGITS) for v in values]


def _stat(values: list[float]) -> list[float]:
    """[low, mean, high] over seeds."""
    stat = Stat.of(values)
    return [round(stat.low, DIGITS), round(stat.mean, DIGITS), round(stat.high, DIGITS)]


def _settings(run: RunConfig) -> dict[str, Any]:
    """What a session must match (noise) or is told about (learner) of a run's config."""
    sim = run.train.sim
    return {"world": run.world, "variant": run.train.variant, "grlpr": run.train.learn.grlpr,
            "rho": sim.rho, "prolongation": sim.prolongation, "sigma": sim.sigma,
            "escape_actions": sim.escape_actions, "episodes_total": run.train.episodes}


def _identity(reading: dict[str, Any], settings: dict[str, Any], seed: int,
              summary: dict[str, float]) -> str:
    """One run's fingerprint: its reading, settings, seed and summary numbers."""
    return json.dumps([reading, settings, seed, [summary[k] for k in SUMMARY]], sort_keys=True)


def _calibration_curves(results: Path) -> dict[str, Path]:
    """The curves of the calibration study's Fig. 5 jobs, by :func:`_identity`."""
    folder = results / "calibration"
    found: dict[str, Path] = {}
    with open(folder / "jobs.csv", newline="") as f:
        keys = [row["key"] for row in csv.DictReader(f) if row["kind"] == "fig5"]
    for key in keys:
        job = folder / "jobs" / key
        config = json.loads((job / "config.json").read_text())
        done = json.loads((job / "done.json").read_text())
        train, sim = config["train"], config["train"]["sim"]
        settings = {"world": CALIBRATION_WORLD, "variant": train["variant"],
                    "grlpr": train["learn"]["grlpr"], "rho": sim["rho"],
                    "prolongation": sim["prolongation"], "sigma": sim["sigma"],
                    "escape_actions": sim["escape_actions"], "episodes_total": train["episodes"]}
        summary = {k: float(done[k]) for k in SUMMARY}
        found[_identity(config["job"]["reading"], settings, int(config["seed"]), summary)] = \
            job / "curves.csv"
    return found


def _smoothed_success(path: Path, final: float) -> tuple[np.ndarray, np.ndarray]:
    """(episodes, moving mean of the test success) of one run; ValueError when its last
    value is not the runs CSV's final success (then the curve is not that run's)."""
    blocks = read_curves(path)
    success = smooth(np.array([b.success_rate for b in blocks]), SMOOTH_BLOCKS)
    if abs(success[-1] - final) > 1e-9:
        raise ValueError(f"{path}: its last {SMOOTH_BLOCKS} blocks give {success[-1]}, the runs "
                         f"CSV says {final}")
    return np.array([b.episode for b in blocks], dtype=np.int64), success


def _band(curves: list[tuple[np.ndarray, np.ndarray]]) -> dict[str, list[Any]]:
    episodes = curves[0][0]
    if any(not np.array_equal(e, episodes) for e, _ in curves):
        raise ValueError("the seeds' curves have different test blocks")
    data = np.stack([s for _, s in curves])
    return {"episodes": [int(e) for e in episodes], "success_low": _rounded(data.min(axis=0)),
            "success_mean": _rounded(data.mean(axis=0)),
            "success_high": _rounded(data.max(axis=0))}


def _rows(path: Path) -> dict[str, list[dict[str, str]]]:
    """The rows of a runs CSV by series label."""
    found: dict[str, list[dict[str, str]]] = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            found.setdefault(row["series"], []).append(row)
    return found


def _settings_of(results: Path, reading: str) -> Iterator[dict[str, Any]]:
    """One entry per (experiment, series) of ``reading`` that has rows in its runs CSV."""
    calibration = _calibration_curves(results)
    setup = Setup.of(FULL, reading)
    reading_dump = setup.reading.model_dump(mode="json")
    for make_plan in PLANS:
        plan = make_plan(setup)
        path = results / reading / plan.name / f"{plan.name}-runs.csv"
        if not path.is_file():
            continue
        rows = _rows(path)
        for series in plan.series:
            found = sorted(rows.get(series.label, []), key=lambda row: int(row["seed"]))
            if not found:
                continue
            settings = _settings(series.run)
            curves = []
            for row in found:
                summary = {k: float(row[k]) for k in SUMMARY}
                kept = results / "runs" / row["key"] / "curves.csv"
                identity = _identity(reading_dump, settings, int(row["seed"]), summary)
                source = kept if kept.is_file() else calibration.get(identity)
                if source is not None:
                    curves.append(_smoothed_success(source, summary["final_success_rate"]))
            entry: dict[str, Any] = {
                "reading": reading, "label": series.label, "experiment": plan.name, **settings,
                "seeds": [int(row["seed"]) for row in found],
                "keys": [row["key"] for row in found],
                "final_success": _stat([float(row["final_success_rate"]) for row in found]),
                "final_collision": _stat([float(row["final_collision_rate"]) for row in found])}
            # a band only when every seed's curve is kept (a partial band would look narrower)
            yield {**entry, **(_band(curves) if len(curves) == len(found) else {})}


def build(results: Path = RESULTS) -> dict[str, Any]:
    """The reference data of every reading with results: one band per setting (a series in
    two experiments, fig5's rho = 20 in fig5-prolong too, is one setting: the same runs)."""
    bands: dict[tuple[Any, ...], dict[str, Any]] = {}
    for reading in READINGS:
        for entry in _settings_of(results, reading):
            setting = (reading, entry["rho"], entry["prolongation"], entry["sigma"])
            if setting in bands:
                if bands[setting]["keys"] != entry["keys"]:
                    raise ValueError(f"{reading} {entry['label']}: two experiments name "
                                     "different runs for one setting")
                continue
            bands[setting] = entry
    return {"about": "made by `python -m app.reference_data` from docs/results: the 5 seeds "
                     "of `rlpr-lab reproduce all` (runs CSVs; curves where kept, see "
                     "app/reference_data.py); success = test blocks (greedy, fixed starts), "
                     f"moving mean of {SMOOTH_BLOCKS} blocks, then min/mean/max over seeds",
            "smooth_blocks": SMOOTH_BLOCKS, "bands": list(bands.values())}


def dumps(data: dict[str, Any]) -> str:
    """The file's text: one band per line, so a change reads as a change of that setting."""
    head = {k: v for k, v in data.items() if k != "bands"}
    lines = [json.dumps(band) for band in data["bands"]]  # what it is first, then its arrays
    return (json.dumps(head, sort_keys=True)[:-1] + ', "bands": [\n' + ",\n".join(lines)
            + "\n]}\n")


def main() -> None:
    """Rewrite ``app/reference_curves.json`` from ``docs/results``."""
    data = build()
    DATA_FILE.write_text(dumps(data), encoding="utf-8")
    banded = sum("episodes" in band for band in data["bands"])
    print(f"{DATA_FILE}: {len(data['bands'])} settings, {banded} with a band per test block")


if __name__ == "__main__":
    main()
