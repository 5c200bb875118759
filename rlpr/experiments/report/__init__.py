"""Figures, per-experiment CSV tables and ``REPORT.md`` from the finished jobs of a sweep.

Everything here reads what the jobs wrote (``done.json``, ``curves.csv``, ``conf.csv``,
``result.json``); nothing is hard-coded but the paper's claims (each experiment's module).

- :mod:`.markdown`: the text of REPORT.md (the claims table, the differences, the sections);
- :mod:`.measured`: the diagnostics measured when the report is made;
- :mod:`.causes`: why a claim differs, in words, quoting those measurements.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from rlpr.experiments.claims import Claim
from rlpr.experiments.data import eval_results, is_complete
from rlpr.experiments.figures import learning_curves
from rlpr.experiments.plans import Plan, Scale, series_key
from rlpr.experiments.registry import REGISTRY, plans
from rlpr.experiments.report import measured
from rlpr.experiments.report.markdown import markdown
from rlpr.experiments.sweep import SweepResult, job_dir
from rlpr.experiments.tables import copy_trajectories, write_evals_csv, write_runs_csv
from sim.atomic import atomic_write_bytes


def experiment_outputs(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Path]:
    """The figures and CSV tables of one finished experiment, in ``out/<name>/``."""
    folder = out / plan.name
    files = [write_runs_csv(plan, seeds, out, folder)]
    if plan.curves:
        files += learning_curves(plan, seeds, out, folder)
    if plan.evals:
        results = eval_results(plan, scale, seeds, out)
        files.append(write_evals_csv(plan, results, folder))
        files += copy_trajectories(results, out, folder, plan.name)
    own = REGISTRY[plan.name].files
    if own is not None:
        files += own(plan, scale, seeds, out, folder)
    return files


def write_report(out: Path, scale: Scale, seeds: list[int], command: str,
                 sweep: SweepResult | None = None) -> Path:
    """Figures and tables of every experiment finished in ``out``, and ``out/REPORT.md``."""
    done = [p for p in plans(scale).values() if is_complete(p, scale, seeds, out)]
    sections, rows = [], []
    for plan in done:
        files = experiment_outputs(plan, scale, seeds, out)
        rows += REGISTRY[plan.name].claims(plan, scale, seeds, out)
        links = ", ".join(f"[{f.name}]({f.relative_to(out).as_posix()})" for f in files)
        pictures = [f for f in files if f.suffix == ".png"]
        sections.append(f"### {plan.name}: {plan.title}\n\n" + "".join(
            f"![{f.stem}]({f.relative_to(out).as_posix()})\n" for f in pictures)
            + f"\nFiles: {links}\n")
    text = markdown(scale, seeds, command, rows, sections, done, sweep,
                    _diagnostics(scale, seeds, out, rows))
    path = out / "REPORT.md"
    atomic_write_bytes(path, text.encode())
    return path


def _diagnostics(scale: Scale, seeds: list[int], out: Path,
                 rows: list[Claim]) -> measured.Diagnostics | None:
    """The measurements behind the causes, when some claim differs."""
    if not any(c.status == "differs" for c in rows):
        return None
    every = plans(scale)
    fig8 = every["fig8"]
    policy = None
    if seeds:
        policy = job_dir(out, "train", series_key(fig8, fig8.get("tabular"), seeds[0])
                         ) / "policy.npz"
    found = measured.measure(policy)

    def perfect_lines_collisions(name: str) -> float | None:
        """Mean wander collision rate with perfect lines of experiment ``name``, if done."""
        if not is_complete(every[name], scale, seeds, out):
            return None
        return float(np.mean([float(r["collision_rate"])
                              for item, r in eval_results(every[name], scale, seeds, out)
                              if item.rho is None]))

    return dataclasses.replace(found, in_source_world=perfect_lines_collisions("eq5-office"),
                               with_escape=perfect_lines_collisions("fig8-escape"))
