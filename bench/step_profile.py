"""Where a training step's time goes (``rlpr-lab bench --only profile``).

A training step costs several times the work in it, and no stage's share can be read off the
whole loop. So :mod:`bench.step_recording` records a few thousand steps of a real training run
(office, GRLPR, Eq. (1), after a warm-up of the protocol), and each stage's own kernel runs
again over exactly the inputs it had there (:mod:`bench.step_stages`). A stage's figure is its
time per *training* step (its observations, updates and episode starts in the window, over the
window's steps), so the stages add up to a step. Beside them:

* ``whole``: the engine's :func:`rlpr.episodes.learn_episodes` over the same window from the
  same table and Generator; ``unaccounted`` = whole - sum of the stages: what the stages leave
  out (the loop and the calls between the kernels, and running them together in the caches);
* ``observe``: the engine's whole observation (:func:`rlpr.episodes.sense_key`) at the window's
  poses, and ``observe_glue`` = observe - the sensing stages: what the call chain
  sense_key -> observe -> detect_lines, observed_code costs beyond its kernels' work;
  ``empty_observation``: sense_key where no wall is in range, per observation;
* ``tests``: the test blocks per training step: their steps per training step over the
  warm-up's blocks times a test step's cost (``test_step``,
  :func:`rlpr.episodes.greedy_episodes` on the window's final table), and
  ``whole_with_tests``.

Figures: ``step_us_<name>`` with perfect lines and ``step_noisy_us_<name>`` at rho = 20 (holes
drawn once per episode, the calibrated reading); each is the median of the repeats, with its
range in the run's ``ranges``. What shapes them: near walls, visible intervals and segments per
observation, trace entries per update, test steps per training step.
"""

from __future__ import annotations

import copy
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bench import step_stages as st
from bench.step_recording import OBS, Window, copy_table, record
from bench.training import benchmark_config
from rlpr.episodes import greedy_episodes, learn_episodes, new_stats
from rlpr.qlambda import Traces
from rlpr.qtable import QTable
from sim.config import SimConfig
from sim.kernels.sensing import SensorBuffers
from sim.loading import load_world

NOISE = {"step_": None, "step_noisy_": 20}
"""Figure prefix -> rho of the run (None: perfect lines)."""
SENSING = ("cull", "scans", "visibility", "merge", "holes_cut", "jitter", "segments", "regions")
"""The stages inside one observation (sense_key); the holes' drawing is per episode."""
SUMMARY = {
    "sum": "sum of the stages",
    "whole": "whole step (learn_episodes)",
    "unaccounted": "unaccounted (whole - sum)",
    "observe": "  observation as the loop makes it (sense_key)",
    "observe_glue": "  of it beyond its stages (observe - sensing stages)",
    "empty_observation": "  sense_key, no wall in range (µs an observation)",
    "tests": "test blocks, per training step",
    "whole_with_tests": "whole step with its test blocks",
    "test_step": "one test step (greedy_episodes, µs a test step)",
}
"""The rows after the stages."""

Timer = Callable[[int], float]
"""Seconds of ``passes`` replays of one stage over the window."""


def _looping(run: Callable[[int], object]) -> Timer:
    """A kernel that loops its passes itself: one call."""
    def timed(passes: int) -> float:
        start = time.perf_counter()
        run(passes)
        return time.perf_counter() - start
    return timed


def _on_copies(window: Window,
               run: Callable[[QTable, Traces, np.random.Generator], object]) -> Timer:
    """A kernel that changes the table: each pass on its own copy of the window's starting
    table and Generator (copying is not timed)."""
    def timed(passes: int) -> float:
        total = 0.0
        for _ in range(passes):
            table, traces = copy_table(window.start_table), window.traces()
            rng = copy.deepcopy(window.start_rng)
            start = time.perf_counter()
            run(table, traces, rng)
            total += time.perf_counter() - start
        return total
    return timed


def _timers(window: Window) -> dict[str, Timer]:
    """A timer for every stage of the window's configuration, and for the composites."""
    s, a, p, rp, lp = window.store, window.arrays, window.params, window.rp, window.lp
    buf, rng = window.buffers(), np.random.default_rng(1)
    units = buf.lines_geometry if p.merge_collinear else a.walls
    q, key = np.zeros(window.start_table.values.shape[1]), np.zeros(s.obs_key.shape[1], np.int32)
    far = np.array([a.bounds[2] + 2 * p.line_range + 2 * p.landmark_range, a.bounds[3], 0.0])
    timers = {
        "start": _looping(lambda n: st.replay_start(s, a, p, rng, n)),
        "cull": _looping(lambda n: st.replay_cull(s, a.walls, p, buf.near, n)),
        "scans": _looping(lambda n: st.replay_scans(s, a.walls, a.landmarks, p, rng, buf, n)),
        "visibility": _looping(lambda n: st.replay_visibility(s, a.walls, p, buf, n)),
        "merge": _looping(lambda n: st.replay_merge(s, buf, n)),
        "holes_draw": _looping(lambda n: st.replay_holes_draw(s, a.walls, p, rng, buf, n)),
        "holes_cut": _looping(lambda n: st.replay_holes_cut(s, units, buf, n)),
        "jitter": _looping(lambda n: st.replay_jitter(s, rng, buf, n)),
        "segments": _looping(lambda n: st.replay_segments(s, units, p, buf, n)),
        "regions": _looping(lambda n: st.replay_regions(s, rp.split, rp.box_half_size,
                                                        rp.near_depth, n)),
        "table": _on_copies(window, lambda t, _tr, _rng: st.replay_table(s, t, lp.grlpr, q)),
        "policy": _looping(lambda n: st.replay_policy(s, lp.epsilon, rng, n)),
        "advance": _looping(lambda n: st.replay_advance(s, a, p, rng, n)),
        "learn": _on_copies(window, lambda t, tr, _rng: st.replay_learn(s, t, tr, lp, q)),
        "whole": _on_copies(window, lambda t, tr, r: _whole(window, buf, t, tr, r)),
        "observe": _looping(lambda n: st.replay_observation(s, a, p, rp, rng, buf, key, n)),
        "empty_observation": _looping(lambda n: st.replay_empty_observation(
            far, a, p, rp, rng, buf, key, n * window.steps)),
        "test_step": _looping(lambda n: [_test_block(window, buf) for _ in range(n)]),
    }
    if p.rho < 0:
        del timers["holes_draw"], timers["holes_cut"], timers["jitter"]
    if not p.merge_collinear:
        del timers["merge"]
    return timers


def _whole(window: Window, buf: SensorBuffers, table: QTable, traces: Traces,
           rng: np.random.Generator) -> None:
    """The engine's loop over the window: the same episodes from the same table and draws."""
    steps = learn_episodes(window.arrays, window.params, window.rp, window.lp, rng, buf, table,
                           traces, np.zeros((0, 3)), new_stats(window.episodes))
    if steps != window.steps:
        raise RuntimeError(f"the recorded window has {window.steps} steps, the engine's loop "
                           f"{steps}: bench/step_recording.py no longer follows learn_episodes")


def _test_block(window: Window, buf: SensorBuffers) -> int:
    """One test block at the window's end (its own Generator, as rlpr.training's)."""
    stats = new_stats(window.test_starts.shape[0])
    return greedy_episodes(window.arrays, window.params, window.rp, window.lp.grlpr,
                           np.random.default_rng([window.config.seed, 1]), buf,
                           window.end_table, window.test_starts, stats)


def _microseconds(window: Window, repeats: int, seconds: float) -> dict[str, list[float]]:
    """µs per training step of every timer (``test_step`` per test step, ``empty_observation``
    per observation), ``repeats`` times. The timers take turns, so a change of the machine's
    pace shows in every figure's range rather than in one figure."""
    timers = _timers(window)
    passes = {}
    for name, timer in timers.items():  # compile or load, warm the caches, size the clock
        once = max(timer(1), 1e-9)
        passes[name] = max(1, round(seconds / once)) if seconds > 0 else 1
    per = {"test_step": _test_block(window, window.buffers())}
    runs: dict[str, list[float]] = {name: [] for name in timers}
    for _ in range(repeats):
        for name, timer in timers.items():
            spent = timer(passes[name])
            runs[name].append(1e6 * spent / (passes[name] * per.get(name, window.steps)))
    return runs


def _shape(window: Window, prefix: str) -> dict[str, float]:
    """What the costs depend on: means per observation and per update."""
    s, obs, steps = window.store, int(window.store.fill[OBS]), window.steps
    counts = s.obs_count[:obs].mean(axis=0)
    return {f"{prefix}near_walls": round(float(counts[0]), 2),
            f"{prefix}visible_intervals": round(float(counts[1]), 2),
            f"{prefix}segments": round(float(counts[4]), 2),
            f"{prefix}trace_entries": round(float(s.step_int[:steps, 5].mean()), 2),
            f"{prefix}coarse_trace_entries": round(float(s.step_int[:steps, 6].mean()), 2),
            f"{prefix}test_ratio": round(window.test_ratio, 4),
            f"{prefix}window_steps": float(steps)}


def profile_window(window: Window, prefix: str, repeats: int,
                   seconds: float) -> tuple[dict[str, float], dict[str, tuple[float, float]]]:
    """The figures of one window (medians) and their ranges over the repeats."""
    runs = _microseconds(window, repeats, seconds)
    stages = [name for name in st.STAGES if name in runs]

    def each(value: Callable[[int], float]) -> list[float]:
        return [value(k) for k in range(repeats)]

    total = each(lambda k: sum(runs[name][k] for name in stages))
    tests = [t * window.test_ratio for t in runs["test_step"]]
    values = {name: runs[name] for name in stages}
    values.update({
        "sum": total, "whole": runs["whole"],
        "unaccounted": each(lambda k: runs["whole"][k] - total[k]),
        "observe": runs["observe"],
        "observe_glue": each(lambda k: runs["observe"][k] - sum(
            runs[name][k] for name in SENSING if name in runs)),
        "empty_observation": runs["empty_observation"],
        "tests": tests, "whole_with_tests": each(lambda k: runs["whole"][k] + tests[k]),
        "test_step": runs["test_step"],
    })
    figures = {f"{prefix}us_{name}": round(statistics.median(v), 4) for name, v in values.items()}
    ranges = {f"{prefix}us_{name}": (round(min(v), 4), round(max(v), 4))
              for name, v in values.items()}
    return {**figures, **_shape(window, prefix)}, ranges


@dataclass(frozen=True)
class Profile:
    """The figures (medians), their ranges over the repeats and the table to print."""

    figures: dict[str, float]
    ranges: dict[str, tuple[float, float]]
    lines: list[str]


def table_lines(figures: dict[str, float], ranges: dict[str, tuple[float, float]],
                about: str) -> list[str]:
    """The profile as a text table: a row a stage (then the sums), a column a noise level."""
    def cell(prefix: str, name: str) -> str:
        key = f"{prefix}us_{name}"
        if key not in figures:
            return f"{'-':>25}"
        low, high = ranges[key]
        return f"{figures[key]:.3f} [{low:.3f}-{high:.3f}]".rjust(25)

    def label(rho: int | None) -> str:
        return "perfect lines" if rho is None else f"rho = {rho}"

    lines = [f"where a training step's time goes, µs per training step, median [range] ({about})",
             f"  {'':<56}" + "".join(f"{label(rho):>25}" for rho in NOISE.values())]
    lines += [f"  {text:<56}" + "".join(cell(prefix, name) for prefix in NOISE)
              for name, text in [*st.STAGES.items(), *SUMMARY.items()]]
    for prefix, rho in NOISE.items():
        lines.append(
            f"  {label(rho)}: {figures.get(f'{prefix}near_walls', 0):.1f} walls in range, "
            f"{figures.get(f'{prefix}visible_intervals', 0):.1f} visible intervals and "
            f"{figures.get(f'{prefix}segments', 0):.1f} segments an observation; "
            f"{figures.get(f'{prefix}trace_entries', 0):.1f} + "
            f"{figures.get(f'{prefix}coarse_trace_entries', 0):.1f} trace entries an update; "
            f"{figures.get(f'{prefix}test_ratio', 0):.2f} test steps a training step")
    return lines


def measure_profile(warm_up: int, min_steps: int, repeats: int, seconds: float) -> Profile:
    """Record a window after ``warm_up`` episodes at each noise level and time its stages,
    each for about ``seconds`` a repeat (0: one pass)."""
    world = load_world("office")
    figures: dict[str, float] = {}
    ranges: dict[str, tuple[float, float]] = {}
    for prefix, rho in NOISE.items():
        config = benchmark_config().model_copy(update={"sim": SimConfig(rho=rho)})
        window = record(config, world, warm_up, min_steps)
        one, spans = profile_window(window, prefix, repeats, seconds)
        figures.update(one)
        ranges.update(spans)
    about = (f"office, GRLPR, {min_steps:,}+ steps after {warm_up:,} episodes, "
             f"{repeats} repeat{'s' if repeats != 1 else ''}")
    return Profile(figures, ranges, table_lines(figures, ranges, about))


def bench(quick: bool) -> Profile:
    """The ``profile`` entry of ``rlpr-lab bench`` (``--quick``: a small window, one repeat)."""
    if quick:
        return measure_profile(warm_up=200, min_steps=1000, repeats=1, seconds=0.0)
    return measure_profile(warm_up=4000, min_steps=5000, repeats=3, seconds=0.2)
