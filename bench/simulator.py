"""Speed of the simulator, measured the way the trainer runs it (``rlpr-lab bench``).

Each measurement is a plain function ``(BenchSettings) -> float`` (steps per second), so the
command can keep a registry of them and other packages can add their own. The compiled
figures run :func:`sim.kernels.loop.random_policy_steps` (random actions, sensing included)
after a warm-up call, so compilation and cache loading are not timed; each figure is the
median of ``repeats`` runs. The process is pinned to one CPU while measuring
(:func:`one_core`).
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass

import numpy as np

from sim.arrays import WorldArrays, world_arrays
from sim.config import SimConfig
from sim.kernels.loop import random_policy_steps
from sim.kernels.sensing import make_buffers
from sim.loading import load_world
from sim.reference import reference_random_policy_steps

PERFECT = SimConfig()
NOISY = SimConfig(rho=20, noise_redraw="step")


@dataclass(frozen=True)
class BenchSettings:
    """How long to measure. ``steps`` is the compiled loop's length; the slower
    implementations run a fixed fraction of it (at least a minimum)."""

    world: str = "office"
    steps: int = 2_000_000
    repeats: int = 3
    seed: int = 0

    def scaled(self, fraction: float, minimum: int) -> int:
        return max(minimum, int(self.steps * fraction))


def _median_rate(run: Callable[[int], object], steps: int, repeats: int) -> float:
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        run(steps)
        rates.append(steps / (time.perf_counter() - start))
    return statistics.median(rates)


def _arrays(settings: BenchSettings) -> WorldArrays:
    return world_arrays(load_world(settings.world))


def compiled_steps_per_s(settings: BenchSettings, config: SimConfig, steps: int) -> float:
    """Steps per second of the compiled random-policy loop (after a warm-up call)."""
    a = _arrays(settings)
    params = config.kernel_params()
    buffers = make_buffers(a, params)
    rng = np.random.default_rng(settings.seed)

    def run(num_steps: int) -> object:
        return random_policy_steps(a.walls, a.landmarks, a.goal, a.start_vertices,
                                   a.start_offsets, a.start_cdf, params, rng, buffers, num_steps)

    run(1000)  # compile or load the cache, touch the buffers
    return _median_rate(run, steps, settings.repeats)


def sim_steps_per_s(settings: BenchSettings) -> float:
    """Compiled loop, perfect line detection."""
    return compiled_steps_per_s(settings, PERFECT, settings.steps)


def sim_noisy_steps_per_s(settings: BenchSettings) -> float:
    """Compiled loop, rho = 20 holes drawn anew at every step."""
    return compiled_steps_per_s(settings, NOISY, settings.scaled(0.25, 1000))


def reference_steps_per_s(settings: BenchSettings) -> float:
    """The shapely twin of the compiled loop, perfect line detection (fewer steps)."""
    a = _arrays(settings)
    rng = np.random.default_rng(settings.seed)

    def run(num_steps: int) -> object:
        return reference_random_policy_steps(a, PERFECT, rng, num_steps)

    run(20)
    return _median_rate(run, settings.scaled(0.0005, 200), settings.repeats)


def env_steps_per_s(settings: BenchSettings) -> float:
    """The Gymnasium API from Python (one ``step`` call per step, resets included)."""
    from sim.env import RLPRNavEnv

    env = RLPRNavEnv(settings.world, PERFECT)
    actions = np.random.default_rng(settings.seed).integers(0, env.config.num_actions, 1 << 16)
    env.reset(seed=settings.seed)

    def run(num_steps: int) -> object:
        for k in range(num_steps):
            _, _, terminated, truncated, _ = env.step(actions[k & 0xFFFF])
            if terminated or truncated:
                env.reset()
        return None

    run(100)
    return _median_rate(run, settings.scaled(0.01, 500), settings.repeats)


def reference_ratio(results: dict[str, float]) -> float:
    """How many times faster the compiled loop is than its shapely twin, in this run."""
    return results["sim_steps_per_s"] / results["reference_steps_per_s"]


PACE_STEPS = 200_000
"""Steps of :func:`machine_pace` (about a second on this machine on a good day)."""


def machine_pace() -> float:
    """Steps/s of the compiled loop in ``office`` (perfect lines, one short run): how fast this
    machine runs *now*. A shared machine's speed moves (here the same code ran 130,000-360,000
    steps/s on different hours), so ``rlpr-lab bench`` reads it before and after its figures,
    which can then be judged against the machine's state at the time."""
    settings = BenchSettings(steps=PACE_STEPS, repeats=1)
    return compiled_steps_per_s(settings, PERFECT, settings.steps)


def cpu_ticks() -> tuple[int, int] | None:
    """(all, stolen) CPU ticks since boot from ``/proc/stat`` (None where there is none):
    "stolen" is time the hypervisor gave to other machines while this one wanted to run."""
    try:
        with open("/proc/stat") as stat:
            fields = stat.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != "cpu" or len(fields) < 9:
        return None
    ticks = [int(v) for v in fields[1:9]]  # user nice system idle iowait irq softirq steal
    return sum(ticks), ticks[7]


@dataclass
class MachineWatch:
    """The machine's state over a measurement: its pace before and after, and the share of
    the CPU time the hypervisor took (:func:`watch_machine`)."""

    pace_before: float
    pace_after: float | None = None
    ticks_before: tuple[int, int] | None = None
    ticks_after: tuple[int, int] | None = None

    @property
    def steal_share(self) -> float | None:
        if self.ticks_before is None or self.ticks_after is None:
            return None
        total = self.ticks_after[0] - self.ticks_before[0]
        return (self.ticks_after[1] - self.ticks_before[1]) / total if total > 0 else 0.0

    def as_dict(self) -> dict[str, float | None]:
        return {"pace_before_steps_per_s": self.pace_before,
                "pace_after_steps_per_s": self.pace_after, "steal_share": self.steal_share}


@contextmanager
def watch_machine() -> Iterator[MachineWatch]:
    """Read :func:`machine_pace` and the CPU ticks before and after the block."""
    watch = MachineWatch(pace_before=machine_pace(), ticks_before=cpu_ticks())
    yield watch
    watch.ticks_after = cpu_ticks()
    watch.pace_after = machine_pace()


def machine() -> dict[str, object]:
    import numba

    return {
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numpy": np.__version__,
        "platform": platform.platform(),
    }


@contextmanager
def cpu_affinity(cores: Callable[[set[int]], Iterable[int]]) -> Iterator[None]:
    """Run this process on ``cores(current mask)`` (where the OS allows it), restoring the
    mask afterwards; processes started meanwhile inherit it."""
    getter = getattr(os, "sched_getaffinity", None)
    setter = getattr(os, "sched_setaffinity", None)
    if getter is None or setter is None:
        yield
        return
    previous = getter(0)
    setter(0, set(cores(previous)))
    try:
        yield
    finally:
        setter(0, previous)


def all_cores() -> AbstractContextManager[None]:
    """Let this process (and what it starts) use every core, as a user's programs do:
    ``rlpr-lab bench`` pins itself to one core for the kernel figures."""
    return cpu_affinity(lambda _: range(os.cpu_count() or 1))


def one_core() -> AbstractContextManager[None]:
    """Pin this process to one CPU, restoring the mask afterwards."""
    return cpu_affinity(lambda mask: {max(mask)})
