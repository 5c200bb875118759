"""``rlpr-lab bench``: how fast the simulator (and later the trainer, the web app) runs.

The figures come from a registry, :data:`BENCHMARKS`: a name, the function measuring it
(``(BenchSettings) -> float``) and what it means. Another package adds its figures by adding
entries here (e.g. ``rlpr/benchmark.py``'s training speed); :data:`DERIVED` holds figures
computed from others measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass

from app.errors import UserError, first_line
from sim import benchmark
from sim.benchmark import BenchSettings


@dataclass(frozen=True)
class Benchmark:
    """One entry: ``measure`` gives one figure, or several named ones from one run."""

    measure: Callable[[BenchSettings], float | dict[str, float]]
    unit: str
    description: str


def _training(settings: BenchSettings) -> dict[str, float]:
    from rlpr.benchmark import measure_training

    figures = measure_training(quick=settings.repeats == 1)
    return {k: float(v) for k, v in figures.items()}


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
        lambda settings: __import__("app.web.benchmark", fromlist=["bench"]).bench(settings),
        "", "web visualiser: frames/s one client receives at full learning speed, slider-to-"
        "page latency in Chromium, 20 viewers (shared) and 20 tabs: frames/s and server cores"),
    "frames": Benchmark(
        lambda settings: __import__("app.web.bench_frames", fromlist=["bench"]).bench(settings),
        "", "web visualiser: server microseconds per frame of each view (robot, trail, rays, "
        "pieces, regions, chips, Q bars, ...) and of viser's sending, one tab at 50 steps/s"),
    "train": Benchmark(
        _training, "", "the whole training loop (sim, RLPR, learner, test blocks), office, "
        "GRLPR, 40,000 episodes (--quick: fewer, extrapolated)"),
}

DERIVED: dict[str, tuple[Callable[[dict[str, float]], float], tuple[str, ...], str]] = {
    "reference_ratio": (benchmark.reference_ratio, ("sim_steps_per_s", "reference_steps_per_s"),
                        "sim / reference, measured in this run"),
}

QUICK_STEPS = 20_000
_GROUP: dict[str, str] = {}  # figure -> the entry that measured it (entries giving several)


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
    parser.set_defaults(run=run)


def settings_from(args: argparse.Namespace) -> BenchSettings:
    if args.steps is not None and args.steps < 1000:
        raise UserError(f"--steps must be at least 1000, got {args.steps}")
    if args.quick:
        return BenchSettings(world=args.world, steps=args.steps or QUICK_STEPS, repeats=1)
    return BenchSettings(world=args.world, steps=args.steps or BenchSettings.steps)


def measure(names: list[str], settings: BenchSettings) -> dict[str, float]:
    results: dict[str, float] = {}
    with benchmark.one_core():
        for name in names:
            try:
                value = BENCHMARKS[name].measure(settings)
            except Exception as error:  # one broken measurement must not lose the others
                print(f"rlpr-lab bench: {name} failed: {type(error).__name__}: "
                      f"{first_line(error)}", file=sys.stderr)
                continue
            if isinstance(value, dict):
                results.update(value)
                _GROUP.update(dict.fromkeys(value, name))
            else:
                results[name] = value
    for name, (derive, needs, _) in DERIVED.items():
        if all(need in results for need in needs):
            results[name] = derive(results)
    return results


def run(args: argparse.Namespace) -> int:
    settings = settings_from(args)
    from sim.loading import WorldError, load_world

    try:
        load_world(settings.world)
    except WorldError as error:
        raise UserError(str(error)) from error
    results = measure(args.only or list(BENCHMARKS), settings)
    print(f"world {settings.world}, {settings.steps:,} compiled steps, "
          f"median of {settings.repeats}")
    for name, value in results.items():
        if name in BENCHMARKS or name in _GROUP:
            entry = BENCHMARKS[_GROUP.get(name, name)]
            unit, description = entry.unit, entry.description if name not in _GROUP else ""
            if name in _GROUP and name.endswith("_per_s"):
                unit = "steps/s"
            elif name in _GROUP and "seconds" in name:
                unit = "s"
        else:
            unit, description = "x", DERIVED[name][2]
        print(f"  {name:<31} {value:>14,.1f} {unit:<8} {description}")
    if args.json:
        print(json.dumps({**results, "machine": benchmark.machine()}))
    return 0
