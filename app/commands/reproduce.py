"""``rlpr-lab reproduce``: re-run the paper's experiments and write figures and REPORT.md."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from app.commands import compile_first
from app.commands.args import make_out_dir, path_arg
from app.errors import UserError
from rlpr.readings import DEFAULT_READING, get_reading, reading_names

MAX_WORKERS = 4 * (os.cpu_count() or 1)
"""The most --workers processes: each job is one core's work, so more than a few per core
only costs memory (a process per job, 346 for `all`, was accepted)."""

CHOICES = ("fig5", "fig5-prolong", "fig6", "fig7", "fig8", "fig8-escape", "eq5-office",
           "eq5-cause", "fig6-cause", "conf", "transfer-init", "all", "calibration")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "reproduce",
        help="re-run the paper's experiments (Figs. 5-8, Conf, transfer-initialised "
        "learning) and write REPORT.md",
        description="Train and evaluate every run an experiment needs (runs shared between "
        "experiments are done once), through a local process pool or a Dask cluster, then "
        "write figures (PNG, SVG), CSV tables and DIR/REPORT.md with our numbers beside the "
        "paper's. Rerunning with the same DIR resumes: finished runs are not redone. See "
        "docs/reproduce.md.",
    )
    p.add_argument("experiment", choices=CHOICES,
                   help="which experiment (all: every one of the paper's; calibration: the "
                   "study that chose the default reading, docs/results/calibration/PROTOCOL.md)")
    p.add_argument("--seeds", type=int, metavar="N",
                   help="seeds 0..N-1 per run (default 5; with --quick 2)")
    p.add_argument("--out", type=path_arg, required=True, metavar="DIR", help="output folder")
    p.add_argument("--reading", action="append", metavar="NAME",
                   help="which reading of the numbers the paper does not state to run "
                   f"(repeatable: one column of REPORT.md each, the first decides the status "
                   f"and the causes; one of {', '.join(reading_names())}; default "
                   f"{DEFAULT_READING})")
    p.add_argument("--quick", action="store_true",
                   help="smoke scale: 2,000 episodes per run (transfer-init: 600 in loop), "
                   "short evaluations (same code)")
    p.add_argument("--workers", type=int, metavar="K",
                   help="local worker processes (default: all cores)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="run on a Dask distributed scheduler, e.g. tcp://host:8786 (its "
                   "workers must see DIR at the same path)")
    p.add_argument("--dry-run", action="store_true",
                   help="list the jobs and their estimated cost; run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def _check(args: argparse.Namespace) -> None:
    if args.seeds is not None and not 1 <= args.seeds <= 1000:
        raise UserError(f"--seeds: expected a number from 1 to 1000, got {args.seeds}")
    if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
        raise UserError(f"--workers: expected 1 to {MAX_WORKERS} processes on this machine "
                        f"(--dask for more machines), got {args.workers}")
    if args.workers is not None and args.dask:
        raise UserError("--workers and --dask exclude each other (Dask has its own workers)")
    if args.dask and "://" not in args.dask:
        raise UserError(f"--dask: expected a scheduler address like tcp://host:8786, got "
                        f"{args.dask!r}")
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise UserError(f"--out: {out} exists and is not a folder")
    for name in args.reading or []:
        try:
            get_reading(name)
        except ValueError as error:
            raise UserError(f"--reading: {error}") from None


def _readings(args: argparse.Namespace) -> list[str]:
    """The readings to run, in the order given (the first decides the status), no repeats."""
    return list(dict.fromkeys(args.reading or [DEFAULT_READING]))


def run(args: argparse.Namespace) -> int:
    from repro import (
        EXPERIMENTS,
        FULL,
        QUICK,
        SweepError,
        jobs_for,
        open_executor,
        plans,
        run_sweep,
    )

    _check(args)
    if args.experiment == "calibration":
        return _calibration(args)
    scale = QUICK if args.quick else FULL
    seeds = list(range(args.seeds if args.seeds is not None else (2 if args.quick else 5)))
    names = list(EXPERIMENTS) if args.experiment == "all" else [args.experiment]
    readings = _readings(args)
    selected = [plans(scale, reading)[n] for reading in readings for n in names]
    jobs = jobs_for(selected, scale, seeds)
    out: Path = args.out
    if args.dry_run:
        return _dry_run(jobs, out, args.workers)
    make_out_dir(out)
    command = "rlpr-lab reproduce " + " ".join(shlex.quote(a) for a in _argv(args))
    compile_first(("training", "evaluation"), args.quiet)  # once here, not in every worker
    start = time.perf_counter()
    try:
        with open_executor(args.workers, args.dask) as executor:
            sweep = run_sweep(jobs, out, executor, progress=not args.quiet)
    except SweepError as error:
        _report(out, scale, seeds, readings, command, error.result)
        raise UserError(f"{error}\nfinished runs are kept in {out}; rerun to retry") from None
    except OSError as error:  # e.g. the Dask scheduler cannot be reached
        raise UserError(f"--dask {args.dask}: {error}" if args.dask else str(error)) from None
    report = _report(out, scale, seeds, readings, command, sweep)
    print(f"{len(sweep.ran)} job(s) run, {len(sweep.skipped)} reused, "
          f"{time.perf_counter() - start:.1f} s; wrote {report}")
    return 0


def _report(out: Path, *args: Any) -> Path:
    """``REPORT.md`` (:func:`repro.write_report`); a run's file that does not read
    (a curves.csv edited or cut short) is one line naming it."""
    from repro import write_report

    try:
        report: Path = write_report(out, *args)
    except ValueError as error:
        raise UserError(str(error)) from None
    return report


def _argv(args: argparse.Namespace) -> list[str]:
    argv = [args.experiment, "--out", str(args.out)]
    if args.seeds is not None:
        argv += ["--seeds", str(args.seeds)]
    for reading in args.reading or []:
        argv += ["--reading", reading]
    if args.quick:
        argv.append("--quick")
    return argv


def _dry_run(jobs: list[Any], out: Path, workers: int | None) -> int:
    from repro import read_done

    todo = [j for j in jobs if read_done(out, j.kind, j.key) is None]
    for job in todo:
        print(f"{job.kind:5} {job.key} {job.cost:7.1f}  {job.label}")
    cost = sum(j.cost for j in todo)
    cores = workers or os.cpu_count() or 1
    print(f"{len(todo)} of {len(jobs)} job(s) to run; estimated {cost:.0f} core-seconds, "
          f"about {cost / cores / 60:.1f} min on {cores} worker(s)", file=sys.stdout)
    return 0


def _calibration(args: argparse.Namespace) -> int:
    from repro import SweepError, open_executor
    from repro.calibration.atlas import write_atlas
    from repro.calibration.design import screen_design
    from repro.calibration.study import FULL, QUICK, run_study, rung_jobs

    scale = QUICK if args.quick else FULL
    if args.seeds is not None:
        raise UserError("--seeds: the calibration's seeds are fixed by its protocol")
    if args.reading:
        raise UserError("--reading: the calibration chooses among readings by its protocol")
    out: Path = args.out
    if args.dry_run:  # the screen's jobs; later rungs depend on its results
        return _dry_run(rung_jobs(screen_design(scale.design), scale.rungs[0], scale), out,
                        args.workers)
    make_out_dir(out)
    compile_first(("training", "evaluation"), args.quiet)  # once here, not in every worker
    start = time.perf_counter()
    try:
        with open_executor(args.workers, args.dask) as executor:
            study = run_study(out, executor, scale, progress=not args.quiet)
    except SweepError as error:
        raise UserError(f"{error}\nfinished jobs are kept in {out}; rerun to retry") from None
    except OSError as error:
        raise UserError(f"--dask {args.dask}: {error}" if args.dask else str(error)) from None
    files = write_atlas(out, out, scale)
    winner = study.winner.name if study.winner else "none"
    print(f"calibration ({scale.name}): winner {winner}; {study.core_seconds / 3600:.2f} "
          f"core-hours in all; {time.perf_counter() - start:.1f} s now; wrote "
          f"{out / 'study.json'} and the atlas ({len(files)} files)")
    return 0
