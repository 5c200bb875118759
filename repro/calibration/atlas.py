"""The atlas of the calibration (``docs/results/calibration/``): every reading, every figure.

Read from the jobs' ``done.json`` files only, so it can be drawn while the study runs and again
from the committed files. Writes:

- ``atlas.csv``: one row per (reading, rung) with the reading's every value, its calibration
  claims and loss, and every validation figure its jobs measured;
- ``jobs.csv``: one row per job (reading, rung, kind, training noise, seed, key, figures);
- ``sensitivity.png``: for each choice (row) and claim (column), the largest change the
  one-at-a-time screen measured from the base, signed: which claims hang on which choice;
- ``oat-<claim>.png``: each claim over every level of every choice (screen, one seed);
- ``random-<claim>.png``: each claim against each continuous choice over the random design;
- ``halving.png``: the loss of every reading on every rung it reached.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from repro.calibration.design import (
    BASE,
    Candidate,
    combined_readings,
    eligible,
    screen_design,
)
from repro.calibration.study import (
    FULL,
    Claims,
    Rung,
    StudyScale,
    claims_of,
    results_of,
)
from repro.calibration.study_job import EVALUATIONS, eval_name
from sim.atomic import atomic_write_bytes

OFFICE_LIKE = ("loop", "wing", "annex")


@dataclass(frozen=True)
class Row:
    """One reading on one rung."""

    candidate: Candidate
    rung: Rung
    claims: Claims
    figures: dict[str, float]  # every figure, calibration and validation


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else math.nan


def figures_of(results: list[dict[str, Any]]) -> dict[str, float]:
    """Every figure of one reading on one rung (means over the rung's seeds)."""
    found: dict[str, float] = {}
    for rho in (None, 10, 20):
        tag = "perfect" if rho is None else f"rho{rho}"
        fig5 = [r for r in results if r["job"]["kind"] == "fig5" and r["job"]["rho"] == rho]
        found[f"fig5_success_{tag}"] = _mean([r["final_success_rate"] for r in fig5])
        found[f"fig5_collisions_{tag}"] = _mean([r["final_collision_rate"] for r in fig5])
        found[f"fig5_area_{tag}"] = _mean([r["mean_success_over_training"] for r in fig5])
    for rho in (None, 10):
        tag = "perfect" if rho is None else f"rho{rho}"
        sources = [r for r in results if r["job"]["kind"] == "source" and r["job"]["rho"] == rho]
        found[f"conf_{tag}"] = _mean([r["conf_vote"] for r in sources])
    evaluated = [r["evals"] for r in results if r["job"]["evaluate"]]
    for world, rho in EVALUATIONS:
        name = eval_name(world, rho)
        for metric in ("collision_rate", "collisions_per_100m", "mean_clearance",
                       "middle_band_share"):
            found[f"eq5_{name.replace('/', '_')}_{metric}"] = _mean(
                [e[name][metric] for e in evaluated])
    for tag in ("perfect", "rho10"):
        found[f"eq5_office_like_{tag}_collision_rate"] = _mean(
            [found[f"eq5_{w}_{tag}_collision_rate"] for w in OFFICE_LIKE])
    found["core_seconds"] = float(sum(r.get("core_seconds", 0.0) for r in results))
    return found


def collect(out: Path, scale: StudyScale = FULL) -> list[Row]:
    """Every (reading, rung) whose jobs have all finished in ``out``."""
    pool = screen_design(scale.design)
    screen = scale.rungs[0]
    scores = {c.name: claims_of(r).loss for c in pool
              if (r := results_of(c, screen, scale, out)) is not None}
    if "base" in scores:
        pool = pool + [c for c in combined_readings(scores, scale.design)
                       if c.reading not in {p.reading for p in pool}]
    rows = []
    for rung in scale.rungs:
        for candidate in pool:
            results = results_of(candidate, rung, scale, out)
            if results is not None:
                rows.append(Row(candidate, rung, claims_of(results), figures_of(results)))
    return rows


# --- tables ------------------------------------------------------------------------------


def write_tables(rows: list[Row], out: Path, folder: Path, scale: StudyScale = FULL
                 ) -> list[Path]:
    fields = list(BASE.model_dump())
    figure_names = list(rows[0].figures) if rows else []
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["reading", "part", "dimension", "eligible", "rung", "episodes", "seeds",
                     *fields, "loss", *figure_names])
    for row in rows:
        values = row.candidate.reading.model_dump(mode="json")
        writer.writerow([row.candidate.name, row.candidate.part, row.candidate.dimension,
                         eligible(row.candidate.reading), row.rung.name, row.rung.episodes,
                         len(row.rung.seeds), *(values[f] for f in fields),
                         round(row.claims.loss, 6),
                         *(_cell(row.figures[f]) for f in figure_names)])
    paths = [folder / "atlas.csv", folder / "jobs.csv"]
    atomic_write_bytes(paths[0], text.getvalue().encode())
    atomic_write_bytes(paths[1], _jobs_csv(rows, out, scale).encode())
    return paths


def _cell(value: float) -> str:
    return "" if math.isnan(value) else f"{value:.6g}"


def _jobs_csv(rows: list[Row], out: Path, scale: StudyScale) -> str:
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["reading", "rung", "kind", "rho", "seed", "episodes", "key",
                     "final_success_rate", "final_collision_rate", "mean_success_over_training",
                     "conf_vote", "office_eq5_collision_rate", "core_seconds"])
    for row in rows:
        for r in results_of(row.candidate, row.rung, scale, out) or []:
            evals = r.get("evals") or {}
            writer.writerow([row.candidate.name, row.rung.name, r["job"]["kind"],
                             "" if r["job"]["rho"] is None else r["job"]["rho"], r["seed"],
                             r["episodes"], r["key"], r["final_success_rate"],
                             r["final_collision_rate"], r["mean_success_over_training"],
                             r.get("conf_vote", ""),
                             evals.get("office/perfect", {}).get("collision_rate", ""),
                             r.get("core_seconds", "")])
    return text.getvalue()


def write_atlas(out: Path, folder: Path, scale: StudyScale = FULL) -> list[Path]:
    """atlas.csv, jobs.csv and every picture, from the finished jobs in ``out``."""
    from repro.calibration.atlas_plots import write_plots

    rows = collect(out, scale)
    folder.mkdir(parents=True, exist_ok=True)
    return write_tables(rows, out, folder, scale) + write_plots(rows, folder)
