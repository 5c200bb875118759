"""The CSV tables every experiment writes, and its trajectory pictures copied beside them."""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

from repro.configs import METHODS
from repro.data import EvalResult, series_runs
from repro.plans import Plan
from repro.sweep import job_dir
from sim.atomic import atomic_write_bytes

EVAL_COLUMNS = ("collision_rate", "collisions_per_100m", "mean_clearance", "middle_band_share",
                "mean_distance", "mean_steps", "conf")


def write_csv(path: Path, header: list[str], rows: list[list[object]]) -> Path:
    """Write a CSV table atomically; returns ``path``."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    atomic_write_bytes(path, text.getvalue().encode())
    return path


def copy_trajectories(results: list[EvalResult], out: Path, folder: Path,
                      name: str) -> list[Path]:
    """Copy the trajectory pictures of the evaluations that drew them into ``folder``."""
    copied = []
    for item, result in results:
        source = job_dir(out, "eval", result["key"])
        for suffix in (".png", ".svg"):
            picture = source / f"trajectories{suffix}"
            if picture.is_file():
                tag = "perfect" if item.rho is None else f"rho{item.rho}"
                if item.tau_prime != "piece":  # the what-if beside the paper's (eq5-cause)
                    tag += f"-tau-by-{item.tau_prime}"
                series = re.sub(r"[^A-Za-z0-9-]", "", item.series)  # a safe file name
                stem = f"{name}-trajectories-{item.method}-{series}-{item.world}-{tag}"
                target = folder / f"{stem}{suffix}"
                atomic_write_bytes(target, picture.read_bytes())
                copied.append(target)
    return copied


def write_runs_csv(plan: Plan, seeds: list[int], out: Path, folder: Path) -> Path:
    """One row per (series, seed): the run's key and headline numbers."""
    rows: list[list[object]] = []
    for series in plan.series:
        for r in series_runs(plan, series.label, seeds, out):
            rows.append([series.label, r.seed, r.key, r.summary["final_success_rate"],
                         r.summary["final_collision_rate"], float(r.success.mean()),
                         r.conf[-1]["conf_vote"] if r.conf else "", r.summary["episodes"],
                         r.summary["seconds"], f"runs/{r.key}/curves.csv"])
    return write_csv(folder / f"{plan.name}-runs.csv",
                     ["series", "seed", "key", "final_success_rate", "final_collision_rate",
                      "mean_success_over_training", "final_conf_vote", "episodes", "seconds",
                      "curves"], rows)


def write_evals_csv(plan: Plan, results: list[EvalResult], folder: Path) -> Path:
    """One row per evaluation: method, source, checkpoint, world, target rho, seed, metrics,
    how tau' was computed ('piece' the paper's, 'wall' eq5-cause's what-if)."""
    rows: list[list[object]] = [
        [METHODS[item.method], item.series, r["checkpoint"], item.world,
         "" if item.rho is None else item.rho, r["seed"],
         *(("" if r.get(c) is None else r[c]) for c in EVAL_COLUMNS), item.tau_prime, r["key"]]
        for item, r in results]
    return write_csv(folder / f"{plan.name}-evals.csv",
                     ["method", "source", "checkpoint", "world", "target_rho", "seed",
                      *EVAL_COLUMNS, "tau_prime", "key"], rows)
