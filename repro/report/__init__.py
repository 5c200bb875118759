"""Figures, per-experiment CSV tables and ``REPORT.md`` from the finished jobs of a sweep.

Everything here reads what the jobs wrote (``done.json``, ``curves.csv``, ``conf.csv``,
``result.json``); nothing is hard-coded but the paper's claims (each experiment's module).
A report covers one or more readings: each gets its figures and tables in
``out/<reading>/<experiment>/`` and a column of the claims table; the first reading is the one
the status column and the causes are about.

- :mod:`.markdown`: the text of REPORT.md (the claims table, the differences, the sections);
- :mod:`.measured`: the diagnostics measured when the report is made;
- :mod:`.causes`: why a claim differs, in words, quoting those measurements.
"""

from __future__ import annotations

from pathlib import Path

from repro.data import eval_results, is_complete
from repro.experiments.figures import learning_curves
from repro.experiments.tables import copy_trajectories, write_evals_csv, write_runs_csv
from repro.plans import Plan, Scale
from repro.registry import REGISTRY, plans
from repro.report import measured
from repro.report.markdown import ReadingReport, markdown
from repro.sweep import SweepResult
from rlpr.readings import get_reading
from sim.atomic import atomic_write_bytes


def experiment_outputs(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Path]:
    """The figures and CSV tables of one finished experiment, in ``out/<reading>/<name>/``."""
    folder = out / plan.reading / plan.name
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


def reading_report(out: Path, scale: Scale, seeds: list[int], reading: str) -> ReadingReport:
    """The claims and the files of every experiment of ``reading`` finished in ``out``."""
    done = [p for p in plans(scale, reading).values() if is_complete(p, scale, seeds, out)]
    claims, files = [], {}
    for plan in done:
        files[plan.name] = experiment_outputs(plan, scale, seeds, out)
        claims += REGISTRY[plan.name].claims(plan, scale, seeds, out)
    return ReadingReport(reading, get_reading(reading), done, claims, files)


def write_report(out: Path, scale: Scale, seeds: list[int], readings: list[str], command: str,
                 sweep: SweepResult | None = None) -> Path:
    """Figures and tables of every experiment finished in ``out`` for each of ``readings``, and
    ``out/REPORT.md`` with one column of our numbers per reading."""
    reports = [reading_report(out, scale, seeds, name) for name in readings]
    first = reports[0]
    diagnostics = None
    if any(c.status == "differs" for c in first.claims):
        diagnostics = measured.measure(out, scale, seeds, first.name)
    text = markdown(out, scale, seeds, command, reports, sweep, diagnostics)
    path = out / "REPORT.md"
    atomic_write_bytes(path, text.encode())
    return path
