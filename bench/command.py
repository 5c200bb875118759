"""``rlpr-lab bench``: how fast the simulator (and later the trainer, the web app) runs.

The figures come from a registry, :data:`BENCHMARKS`: a name, the function measuring it
(``(BenchSettings) -> float``) and what it means. Another package adds its figures by adding
entries here (e.g. ``bench/training.py``'s training speed); :data:`DERIVED` holds figures
computed from others measured in the same run. An entry that repeats its measurement can
return :class:`Figures`: the medians, their ranges over the repeats (printed beside them and
saved as the run's ``ranges``) and a table of its own to print after the figures.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import shlex
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from app.errors import UserError, first_line
from bench import simulator as benchmark
from bench.simulator import BenchSettings


@dataclass(frozen=True)
class Figures:
    """Several figures of one entry with what a plain dict cannot say: each one's range over
    the entry's repeats (its value is their median) and lines to print after the figures."""

    values: dict[str, float]
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)
    report: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Benchmark:
    """One entry: ``measure`` gives one figure, or several named ones from one run."""

    measure: Callable[[BenchSettings], float | dict[str, float] | Figures]
    unit: str
    description: str


class Skipped(Exception):
    """A figure that cannot be measured here; the message says why and what to do."""


def _web(module: str, needs: tuple[str, ...]) -> Callable[[BenchSettings], dict[str, float]]:
    """The ``bench`` function of ``bench.<module>``, which needs ``needs`` (the test extras:
    a plain ``pip install -e .`` has no httpx or playwright)."""

    def measure(settings: BenchSettings) -> dict[str, float]:
        missing = [name for name in needs if importlib.util.find_spec(name) is None]
        if missing:
            raise Skipped(f"needs {' and '.join(missing)}: pip install -e '.[test]'")
        figures: dict[str, float] = importlib.import_module(f"bench.{module}").bench(settings)
        return figures

    return measure


def _training(settings: BenchSettings) -> dict[str, float]:
    from bench.training import measure_training

    figures = measure_training(quick=settings.repeats == 1)
    return {k: float(v) for k, v in figures.items()}


def _profile(settings: BenchSettings) -> Figures:
    from bench.step_profile import bench

    profile = bench(quick=settings.repeats == 1)
    return Figures(profile.figures, profile.ranges, profile.lines)


BENCHMARKS: dict[str, Benchmark] = {
    "sim_steps_per_s": Benchmark(
        benchmark.sim_steps_per_s, "steps/s",
        "compiled loop, random policy, perfect lines, one core"),
    "sim_noisy_steps_per_s": Benchmark(
        benchmark.sim_noisy_steps_per_s, "steps/s",
        "compiled loop, rho = 20 holes drawn every step, one core"),
    "reference_steps_per_s": Benchmark(
        benchmark.reference_steps_per_s, "steps/s",
        "shapely reference loop, perfect lines, one core"),
    "env_steps_per_s": Benchmark(
        benchmark.env_steps_per_s, "steps/s", "Gymnasium env.step() from Python"),
    "web": Benchmark(
        _web("web", ("httpx", "playwright")),
        "", "web visualiser: frames/s one client receives at full learning speed, slider-to-"
        "page latency and time to the first frame in Chromium, 20 viewers (shared), 20 and "
        "40 tabs (one process, and 40 with --workers 2): frames/s and server cores"),
    "soak": Benchmark(
        _web("soak", ("httpx",)),
        "", "web visualiser, 10 minutes of tabs joining and leaving (--workers 2): errors in "
        "the server log, memory growth, sessions left, threads and open files"),
    "churn": Benchmark(
        _web("churn", ("httpx",)),
        "", "web visualiser, 20 tabs on one process: the longest wait for a frame of the tabs "
        "that stay while 10 leave at once, then while 10 join (median over those tabs)"),
    "frames": Benchmark(
        _web("frames", ("httpx",)),
        "", "web visualiser: server microseconds per frame of each view (robot, trail, rays, "
        "pieces, regions, chips, Q bars, ...) and of viser's sending, one tab at 50 steps/s"),
    "train": Benchmark(
        _training, "", "the whole training loop (sim, RLPR, learner, test blocks), office, "
        "GRLPR, 40,000 episodes (--quick: fewer, extrapolated)"),
    "profile": Benchmark(
        _profile, "", "where a training step's time goes: µs per training step of each stage "
        "(sensing, line detection and noise, region bits, collision, learner, test blocks), "
        "replayed over steps recorded from training, perfect lines and rho = 20"),
}

DERIVED: dict[str, tuple[Callable[[dict[str, float]], float], tuple[str, ...], str]] = {
    "reference_ratio": (benchmark.reference_ratio, ("sim_steps_per_s", "reference_steps_per_s"),
                        "sim / reference, measured in this run"),
}

QUICK_STEPS = 20_000
_GROUP: dict[str, str] = {}  # figure -> the entry that measured it (entries giving several)
_RANGES: dict[str, tuple[float, float]] = {}  # figure -> its range over its entry's repeats
_REPORTS: dict[str, list[str]] = {}  # entry -> the lines it prints after the figures


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "bench", help="measure the simulator's and the trainer's speed",
        description="Measure speed on one core: the simulator (office world, random policy), "
        "its shapely reference, the Gymnasium env and the whole training loop.",
    )
    parser.add_argument("--json", action="store_true",
                        help="end with one line of JSON holding every figure")
    parser.add_argument("--steps", type=int, default=None, metavar="N",
                        help=f"steps of the compiled loop (default {BenchSettings.steps:,}; "
                        "slower implementations run a fraction of it)")
    parser.add_argument("--quick", action="store_true",
                        help=f"a fast smoke run ({QUICK_STEPS:,} steps, one repeat)")
    parser.add_argument("--only", action="append", choices=sorted(BENCHMARKS), metavar="NAME",
                        help="measure only this figure (repeatable); one of "
                        + ", ".join(sorted(BENCHMARKS)))
    parser.add_argument("--world", default="office", help="world name or file (default office)")
    parser.add_argument("--save", type=Path, metavar="DIR",
                        help="also write the run's JSON, with its date and command line, as a new "
                        "file in DIR (docs/results/bench; then: python -m bench.table)")
    parser.set_defaults(run=run)


def settings_from(args: argparse.Namespace) -> BenchSettings:
    if args.steps is not None and args.steps < 1000:
        raise UserError(f"--steps must be at least 1000, got {args.steps}")
    if args.quick:
        return BenchSettings(world=args.world, steps=args.steps or QUICK_STEPS, repeats=1)
    return BenchSettings(world=args.world, steps=args.steps or BenchSettings.steps)


def measure(names: list[str], settings: BenchSettings) -> dict[str, float]:
    results: dict[str, float] = {}
    _RANGES.clear()
    _REPORTS.clear()
    with benchmark.one_core():
        for name in names:
            try:
                value = BENCHMARKS[name].measure(settings)
            except Skipped as reason:
                print(f"rlpr-lab bench: {name} skipped: {reason}", file=sys.stderr)
                continue
            except Exception as error:  # one broken measurement must not lose the others
                print(f"rlpr-lab bench: {name} failed: {type(error).__name__}: "
                      f"{first_line(error)}", file=sys.stderr)
                continue
            if isinstance(value, Figures):
                _RANGES.update(value.ranges)
                _REPORTS[name] = value.report
                value = value.values
            if isinstance(value, dict):
                results.update(value)
                _GROUP.update(dict.fromkeys(value, name))
            else:
                results[name] = value
    for name, (derive, needs, _) in DERIVED.items():
        if all(need in results for need in needs):
            results[name] = derive(results)
    return results


_UNITS = (("fps", "frames/s"), ("frames_per_s", "frames/s"), ("_per_s", "steps/s"),
          ("_us", "µs"), ("_ms", "ms"), ("seconds", "s"), ("_s", "s"), ("cores", "cores"),
          ("ratio", "x"), ("growth", "x"))


def _unit(name: str) -> str:
    """The unit of a figure of an entry that gives several, from its name."""
    for part, unit in _UNITS:
        if part in name and (part != "_s" or name.endswith("_s")):
            return unit
    return ""


def run(args: argparse.Namespace) -> int:
    settings = settings_from(args)
    if args.save is not None and args.save.exists() and not args.save.is_dir():
        raise UserError(f"--save {args.save}: a file, not a folder")  # before minutes of work
    from sim.loading import WorldError, load_world

    try:
        load_world(settings.world)
    except WorldError as error:
        raise UserError(str(error)) from error
    with benchmark.one_core(), benchmark.watch_machine() as watch:
        results = measure(args.only or list(BENCHMARKS), settings)
    print(f"world {settings.world}, {settings.steps:,} compiled steps, "
          f"median of {settings.repeats}")
    steal = watch.steal_share
    print(f"  machine pace {watch.pace_before:,.0f} -> {watch.pace_after or 0:,.0f} compiled "
          "steps/s before and after (a shared machine's speed moves: read the figures with it)"
          + ("" if steal is None else f"; CPU taken by the host meanwhile {100 * steal:.1f} %"))
    for name, value in results.items():
        if name in BENCHMARKS or name in _GROUP:
            entry = BENCHMARKS[_GROUP.get(name, name)]
            unit, description = entry.unit, entry.description if name not in _GROUP else ""
            if name in _GROUP:
                unit = _unit(name)
        else:
            unit, description = "x", DERIVED[name][2]
        shown = f"{value:>14,.3f}" if 0 < abs(value) < 1 else f"{value:>14,.1f}"
        if name in _RANGES:
            description = f"range {_RANGES[name][0]:,.3f}-{_RANGES[name][1]:,.3f}"
        print(f"  {name:<31} {shown} {unit:<8} {description}")
    for name in args.only or list(BENCHMARKS):
        for line in _REPORTS.get(name, []):
            print(line)
    record: dict[str, object] = {**results,
                                 "machine": {**benchmark.machine(), **watch.as_dict()}}
    ranges = {name: list(_RANGES[name]) for name in results if name in _RANGES}
    if ranges:
        record["ranges"] = ranges
    if args.json:
        print(json.dumps(record))
    if args.save is not None:  # after printing: a folder that refuses it loses no figure
        from bench.table import save_run

        saved = save_run(args.save, record, args.only, command_line(args))
        print(f"rlpr-lab bench: saved {saved}", file=sys.stderr)
    return 0


def command_line(args: argparse.Namespace) -> str:
    """The ``rlpr-lab bench`` command line that ``args`` came from (options in a fixed order)."""
    words = ["rlpr-lab", "bench", *[f"--only={name}" for name in args.only or []]]
    words += ["--quick"] * args.quick + ["--json"] * args.json
    words += [] if args.steps is None else [f"--steps={args.steps}"]
    words += [] if args.world == "office" else [f"--world={args.world}"]
    return shlex.join([*words, f"--save={args.save}"])
