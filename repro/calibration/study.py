"""The calibration study (``rlpr-lab reproduce calibration``): screen, successive halving, finals.

The protocol (``docs/results/calibration/PROTOCOL.md``) in code:

1. **screen**: every reading of :func:`~.design.screen_design`, then the combined readings
   built from the one-at-a-time results, at :attr:`Rung.episodes` episodes and the rung's seeds;
2. each further rung keeps the :attr:`Rung.keep` *eligible* readings of lowest loss on the
   rung before and runs them with more episodes and seeds; the last rung is the finals at the
   full protocol (40,000 episodes, 5 seeds);
3. the winner is the finalist of lowest loss (ties: higher mean success, then fewer Eq. (5)
   collisions, then name).

:func:`loss` uses only the calibration claims (Fig. 5 success at perfect lines, rho = 10 and
rho = 20; Eq. (5) wander collisions in ``office``, perfect lines). Everything else a job
measures is validation, for the atlas. ``study.json`` records every rung's ranking.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from repro.calibration.design import (
    Candidate,
    combined_readings,
    eligible,
    screen_design,
)
from repro.calibration.study_job import KIND, CalibrationRun, calibration_job
from repro.sweep import Job, job_key, read_done, run_sweep, write_json

TARGET_SUCCESS = 0.95  # [paper] "up to rho = 20 a success rate of 95 % in tests"
TARGET_COLLISIONS = 0.02  # "the agent navigates collision-free": at most 2 % of 1,000-step runs
FIG5_NOISE = (None, 10, 20)


@dataclass(frozen=True)
class Rung:
    name: str
    episodes: int
    seeds: tuple[int, ...]
    keep: int | None  # eligible readings carried over from the rung before (None: all)


@dataclass(frozen=True)
class StudyScale:
    name: str
    rungs: tuple[Rung, ...]
    design: str  # "full" or "quick" (a handful of readings)
    eval_runs: int = 32  # wander runs of each Eq. (5) evaluation
    eval_steps: int = 1_000


# Amended on 2026-12-15 at 16:55 UTC, after the screen and before any rung-2 result was read
# (docs/results/calibration/README.md, "Amendment"): the screen cost 2.6 times its planned
# core-hours, so rung 2 keeps 8 readings instead of 24 and rung 3 (8 readings, 3 seeds, 40k)
# is dropped; the finals and the selection rule are as planned. The protocol as first written
# had: rung 2 keep 24; rung 3 40,000 episodes, seeds 0-2, keep 8; finals keep 5.
FULL = StudyScale("full", (
    Rung("screen", 10_000, (0,), None),
    Rung("rung 2", 20_000, (0, 1), 8),
    Rung("finals", 40_000, (0, 1, 2, 3, 4), 5),
), "full")
QUICK = StudyScale("quick", (
    Rung("screen", 300, (0,), None),
    Rung("rung 2", 400, (0, 1), 3),
    Rung("finals", 400, (0, 1, 2), 2),
), "quick", eval_runs=4, eval_steps=200)


@dataclass(frozen=True)
class Claims:
    """The calibration claims of one reading on one rung (means over the rung's seeds)."""

    success: tuple[float, float, float]  # Fig. 5 final success: perfect lines, rho 10, rho 20
    office_collisions: float  # Eq. (5) wander collisions in office, perfect lines

    @property
    def loss(self) -> float:
        """Sum of the shortfalls from the paper's figures (0 when every claim holds)."""
        short = sum(max(0.0, TARGET_SUCCESS - s) for s in self.success)
        return short + max(0.0, self.office_collisions - TARGET_COLLISIONS)

    def rank_key(self, name: str) -> tuple[float, float, float, str]:
        return (round(self.loss, 6), -float(np.mean(self.success)), self.office_collisions, name)


def condition_configs(candidate: Candidate, episodes: int, scale: StudyScale
                      ) -> list[dict[str, Any]]:
    """The jobs of one reading: Fig. 5's three GRLPR runs, tabular sources at perfect lines
    and rho = 10 (Conf) and, if different, at the reading's source noise; the source at the
    reading's source noise is the one evaluated."""
    reading = candidate.reading
    values = reading.model_dump(mode="json")
    configs = [CalibrationRun(reading=values, kind="fig5", rho=rho, episodes=episodes)
               for rho in FIG5_NOISE]
    sources = list(dict.fromkeys([None, 10, reading.transfer_source_rho]))
    configs += [CalibrationRun(reading=values, kind="source", rho=rho, episodes=episodes,
                               evaluate=rho == reading.transfer_source_rho,
                               eval_runs=scale.eval_runs, eval_steps=scale.eval_steps)
                for rho in sources]
    return [c.model_dump(mode="json") for c in configs]


def rung_jobs(candidates: list[Candidate], rung: Rung, scale: StudyScale) -> list[Job]:
    jobs = []
    for candidate in candidates:
        for seed in rung.seeds:
            for config in condition_configs(candidate, rung.episodes, scale):
                label = (f"{rung.name} {candidate.name} {config['kind']} rho {config['rho']} "
                         f"seed {seed}")
                jobs.append(Job(KIND, calibration_job, config, seed, job_cost(config), (), label))
    return jobs


def job_cost(config: dict[str, Any]) -> float:
    """Expected core-seconds (first-guess timings on this machine), for the progress bar."""
    per_1000 = 0.75 if config["kind"] == "fig5" else 0.3
    rho = config["rho"]
    if rho is not None:
        per_1000 *= 1.0 + 0.07 * rho if config["kind"] == "fig5" else 0.6
    evaluations = 12.0 if config["evaluate"] else 0.0
    return per_1000 * config["episodes"] / 1000 + evaluations + 1.0


def results_of(candidate: Candidate, rung: Rung, scale: StudyScale, out: Path
               ) -> list[dict[str, Any]] | None:
    """Every job result of a reading on a rung, or None if one is missing."""
    found = []
    for seed in rung.seeds:
        for config in condition_configs(candidate, rung.episodes, scale):
            done = read_done(out, KIND, job_key(KIND, config, seed))
            if done is None:
                return None
            found.append(done)
    return found


def claims_of(results: list[dict[str, Any]]) -> Claims:
    def mean(values: list[float]) -> float:
        return float(np.mean(values)) if values else math.nan

    success = tuple(mean([r["final_success_rate"] for r in results
                          if r["job"]["kind"] == "fig5" and r["job"]["rho"] == rho])
                    for rho in FIG5_NOISE)
    office = mean([r["evals"]["office/perfect"]["collision_rate"] for r in results
                   if r["job"]["evaluate"]])
    return Claims((success[0], success[1], success[2]), office)


@dataclass
class RungResult:
    rung: Rung
    ranking: list[tuple[Candidate, Claims]] = field(default_factory=list)  # best first
    selected: list[str] = field(default_factory=list)  # carried to the next rung


@dataclass
class StudyResult:
    scale: StudyScale
    rungs: list[RungResult]
    winner: Candidate | None
    core_seconds: float


def rank(candidates: list[Candidate], rung: Rung, scale: StudyScale, out: Path
         ) -> list[tuple[Candidate, Claims]]:
    scored = []
    for candidate in candidates:
        results = results_of(candidate, rung, scale, out)
        if results is not None:
            scored.append((candidate, claims_of(results)))
    return sorted(scored, key=lambda pair: pair[1].rank_key(pair[0].name))


Runner = Callable[[list[Job]], None]


def run_study(out: Path, executor: Executor | None, scale: StudyScale = FULL,
              progress: bool = True, runner: Runner | None = None) -> StudyResult:
    """Run (or resume) the whole study in ``out``; returns every rung's ranking and the winner.

    ``runner`` runs a list of jobs (default: :func:`repro.sweep.run_sweep` on
    ``executor``).
    """
    def run(jobs: list[Job]) -> None:
        if not jobs:
            return
        if runner is not None:
            runner(jobs)
        else:
            assert executor is not None
            run_sweep(jobs, out, executor, progress=progress)

    pool = screen_design(scale.design)
    results: list[RungResult] = []
    for index, rung in enumerate(scale.rungs):
        if index > 0:
            previous = results[-1]
            keep = [c for c, _ in previous.ranking if eligible(c.reading)][: rung.keep]
            previous.selected = [c.name for c in keep]
            pool = keep
        run(rung_jobs(pool, rung, scale))
        if index == 0:
            losses = {c.name: claims.loss for c, claims in rank(pool, rung, scale, out)}
            combined = [c for c in combined_readings(losses, scale.design)
                        if c.reading not in {p.reading for p in pool}]
            run(rung_jobs(combined, rung, scale))
            pool = pool + combined
        results.append(RungResult(rung, rank(pool, rung, scale, out)))
    finals = results[-1].ranking
    winner = next((c for c, _ in finals if eligible(c.reading)), None)
    study = StudyResult(scale, results, winner, core_seconds(out))
    write_json(out / "study.json", study_json(study))
    return study


def core_seconds(out: Path) -> float:
    """CPU seconds of every finished calibration job in ``out``."""
    import json

    total = 0.0
    for done in (out / "jobs").glob("*/done.json"):
        try:
            total += float(json.loads(done.read_text()).get("core_seconds", 0.0))
        except (OSError, ValueError):
            continue
    return total


def study_json(study: StudyResult) -> dict[str, Any]:
    return {
        "scale": study.scale.name,
        "winner": None if study.winner is None else study.winner.name,
        "winner_reading": None if study.winner is None
        else study.winner.reading.model_dump(mode="json"),
        "core_hours": round(study.core_seconds / 3600, 3),
        "rungs": [{
            "name": r.rung.name, "episodes": r.rung.episodes, "seeds": list(r.rung.seeds),
            "selected_for_next": r.selected,
            "ranking": [{"name": c.name, "part": c.part, "eligible": eligible(c.reading),
                         "loss": claims.loss, "success": list(claims.success),
                         "office_collisions": claims.office_collisions,
                         "reading": c.reading.model_dump(mode="json")}
                        for c, claims in r.ranking],
        } for r in study.rungs],
    }
