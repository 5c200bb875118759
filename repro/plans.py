"""What an experiment is made of: its scale, its reading, its runs (series), its evaluations,
its jobs.

Every run is defined by its config alone (world, reading, the experiment's settings,
checkpoints, Conf interval: :class:`~repro.configs.RunConfig`); its key hashes that
config and the seed, so experiments that need the same run share it (fig5's rho = 20 run is
fig5-prolong's "without", fig7's GRLPR run with perfect lines is fig8's ad-hoc source, conf's
tabular run at the reading's ``transfer_source_rho`` is fig8's Eq. (5) / Eq. (2) source), and
the runs of two readings never clash. The experiments themselves are one module each
(``fig5.py`` ... ``transfer_init.py``); ``docs/reproduce.md`` describes them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from repro.configs import (
    METHODS,
    EvalJobConfig,
    LearnSettings,
    RunConfig,
    SimSettings,
    TrainSettings,
    checkpoint_episodes,
)
from repro.experiment_worlds import SOURCE_WORLD
from repro.jobs import eval_job, train_job
from repro.sweep import Job, job_key
from rlpr.readings import DEFAULT_READING, READINGS, Reading, get_reading
from rlpr.regions import TauPrime, Variant

if TYPE_CHECKING:
    from repro.claims import Claim



@dataclass(frozen=True)
class Scale:
    """How big the experiments are: the paper's (full) or a smoke-sized one (quick)."""

    name: str
    episodes: int
    checkpoints: int  # evenly spaced over training, the last at the end
    conf_every: int  # episodes between two Conf(pi') measurements
    eval_runs: int  # wander runs per evaluation
    eval_steps: int  # steps per wander run
    transfer_episodes: int = 10_000  # transfer-init: goal-directed episodes in the target world


FULL = Scale("full", episodes=40_000, checkpoints=5, conf_every=1_000, eval_runs=32,
             eval_steps=1_000, transfer_episodes=10_000)
QUICK = Scale("quick", episodes=2_000, checkpoints=5, conf_every=200, eval_runs=8, eval_steps=300,
              transfer_episodes=600)


@dataclass(frozen=True)
class Series:
    """One condition of an experiment: a label and its run config.

    ``init_from``: the label of another series of the plan whose run of the same seed
    initialises this one (its ``RunConfig.init_from`` is that run's key, see
    :func:`series_config`).
    """

    label: str
    run: RunConfig
    init_from: str | None = None


@dataclass(frozen=True)
class EvalItem:
    """One evaluation of an experiment (repeated for every seed)."""

    method: str
    series: str  # label of the source run in the experiment's series
    checkpoint_index: int  # 0-based; -1 is the last (the end of training)
    rho: int | None
    world: str  # where the policy wanders
    trajectories_seed0: bool = False
    tau_prime: TauPrime = "piece"  # "wall": the what-if of rlpr.regions.TauPrime (eq5-cause)


@dataclass(frozen=True)
class Plan:
    """An experiment: the runs whose curves it shows and the evaluations it makes."""

    name: str
    title: str
    series: tuple[Series, ...]
    evals: tuple[EvalItem, ...] = ()
    curves: bool = True  # show learning curves of the series
    reading: str = DEFAULT_READING  # the name of the reading its runs follow

    def get(self, label: str) -> Series:
        """The series called ``label`` (KeyError naming the known ones otherwise)."""
        for series in self.series:
            if series.label == label:
                return series
        raise KeyError(f"{self.name} has no series {label!r}: expected one of "
                       f"{', '.join(s.label for s in self.series)}")


@dataclass(frozen=True)
class Setup:
    """One scale under one reading: what an experiment's plan is built from."""

    scale: Scale
    reading_name: str
    reading: Reading

    @staticmethod
    def of(scale: Scale, reading: str = DEFAULT_READING) -> Setup:
        """The named reading (ValueError naming the known ones otherwise)."""
        return Setup(scale, reading, get_reading(reading))

    def run(self, *, variant: Variant = "eq1", grlpr: bool = True, rho: int | None = None,
            prolongation: float = 0.0, sigma: float = 1.0, world: str = SOURCE_WORLD,
            episodes: int | None = None, escape_actions: bool = False,
            step_limit: int | None = None) -> RunConfig:
        """A training run under this reading with the experiment's own settings.

        ``step_limit``: a what-if (fig6-cause), not the paper's: the reading with this one
        value changed, recorded as such in the run's reading (so in its key); None keeps the
        reading's."""
        reading = self.reading if step_limit is None else Reading.model_validate(
            {**self.reading.model_dump(), "step_limit": step_limit})
        settings = TrainSettings(
            episodes=self.scale.episodes if episodes is None else episodes, variant=variant,
            sim=SimSettings(rho=rho, prolongation=prolongation, sigma=sigma,
                            escape_actions=escape_actions),
            learn=LearnSettings(grlpr=grlpr))
        return RunConfig(world=world, reading=reading.model_dump(mode="json"),
                         train=settings, checkpoints=self.scale.checkpoints,
                         conf_every=self.scale.conf_every)

    def tabular(self, rho: int | None = None, **settings: Any) -> RunConfig:
        """A tabular run with split regions (Section 5's Eq. (5) sources)."""
        return self.run(variant="split", grlpr=False, rho=rho, **settings)

    @property
    def source_rho(self) -> int | None:
        """The line noise of Fig. 8's tabular source: the reading's ``transfer_source_rho``."""
        return self.reading.transfer_source_rho


ClaimsFunction = Callable[[Plan, Scale, list[int], Path], list["Claim"]]
FilesFunction = Callable[[Plan, Scale, list[int], Path, Path], list[Path]]


@dataclass(frozen=True)
class Experiment:
    """One experiment of ``rlpr-lab reproduce``: its plan, its claims, its own files."""

    name: str
    plan: Callable[[Setup], Plan]
    claims: ClaimsFunction  # (plan, scale, seeds, out) -> the rows of REPORT.md's table
    # (plan, scale, seeds, out, folder) -> the figures and tables of this experiment beyond the
    # ones every experiment gets (runs CSV, evaluations CSV, trajectory pictures)
    files: FilesFunction | None = None


def series_config(plan: Plan, series: Series, seed: int) -> RunConfig:
    """The run config of ``series`` for ``seed``; with ``init_from`` it names the source key."""
    if series.init_from is None:
        return series.run
    source = plan.get(series.init_from)
    key = job_key("train", series_config(plan, source, seed).model_dump(), seed)
    return series.run.model_copy(update={"init_from": key})


def series_key(plan: Plan, series: Series, seed: int) -> str:
    return job_key("train", series_config(plan, series, seed).model_dump(), seed)


def checkpoints_of(plan: Plan, label: str) -> list[int]:
    run = plan.get(label).run
    return checkpoint_episodes(run.train.episodes, run.train.test_every, run.checkpoints)


def eval_config(plan: Plan, item: EvalItem, scale: Scale, seed: int) -> EvalJobConfig:
    series = plan.get(item.series)
    return EvalJobConfig(source=series_key(plan, series, seed),
                         checkpoint=checkpoints_of(plan, item.series)[item.checkpoint_index],
                         method=item.method, world=item.world, rho=item.rho,
                         runs=scale.eval_runs, steps=scale.eval_steps,
                         trajectories=item.trajectories_seed0 and seed == 0,
                         tau_prime=item.tau_prime)


# --- jobs and their cost -----------------------------------------------------------------------


MEASURED_TRAIN_FACTOR = {"calibrated": 2.93, "first-guess": 1.90}
"""What the committed reproduction's training took over what :func:`train_episodes_cost`, a
model fitted on first-guess runs of an earlier simulator, gives for it, per reading:
``reproduce all --seeds 5`` measured 9,671 core-seconds (calibrated) and 6,407 (first-guess)
for its 90 runs each (``docs/results/*/*-runs.csv`` hold every run's seconds; a test checks
the estimate of each total stays within 10 %). The calibrated reading's longer episodes (a
704-step limit, a robot that reaches the goal under noise) make the difference."""
MEASURED_EVAL_FACTOR = 4.53
"""The same for the evaluations' steps: their 3,280 jobs of both readings took 992 core-seconds
(docs/results/REPORT.md, the run's own accounting), 138 s of it the fixed part of
:func:`eval_cost` (loading, transferring, drawing)."""


def train_cost(run: RunConfig, reading: str = DEFAULT_READING) -> float:
    """Expected core-seconds of a training run: a model of how episodes, GRLPR, noise and
    transfer-initialisation cost, scaled by the reading's measured factor
    (:data:`MEASURED_TRAIN_FACTOR`; an unknown reading is costed as the default one)."""
    factor = MEASURED_TRAIN_FACTOR.get(reading, MEASURED_TRAIN_FACTOR[DEFAULT_READING])
    own = READINGS.get(reading, READINGS[DEFAULT_READING]).step_limit
    limit = 1.0 - STEP_LIMIT_SHARE + STEP_LIMIT_SHARE * int(run.reading["step_limit"]) / own
    return factor * limit * train_episodes_cost(run) + 2.0


STEP_LIMIT_SHARE = 0.5
"""The share of a run's cost that scales with its step limit, for a run whose reading changes
the named reading's limit (fig6-cause's what-if): its episodes that reach the goal or collide
end before either limit. Measured: 272 of calibrated's 704 steps took 0.6-0.75 of the time
(sigma = 0 and 60 %, three seeds each), this gives 0.69."""


def train_episodes_cost(run: RunConfig) -> float:
    """The base model's core-seconds of a run's episodes (before the reading's factor)."""
    sim, grlpr = run.train.sim, run.train.learn.grlpr
    per_1000 = 0.75 if grlpr else 0.4
    if sim.rho is not None:
        per_1000 *= 1.0 + 0.07 * sim.rho if grlpr else 0.5
    if sim.sigma < 1:
        per_1000 *= 1.0 + 0.6 * (1 - sim.sigma)
    if run.init_from is not None:  # transfer-init: fewer collisions, longer episodes
        per_1000 *= 4.0
    return per_1000 * run.train.episodes / 1000


EVAL_STEP_SHARE = {None: 1.0, 1: 0.9, 10: 0.25, 20: 0.15}
"""The share of its steps a wander run lasts, relative to perfect lines (it ends at the first
collision; under target noise most runs collide early), measured on first-guess sources."""


TAU_BY_WALL_STEP_SHARE = 1.0
"""The step share of eq5-cause's what-if evaluations (tau' by wall identity): their runs mostly
survive (5.6 % collided at target rho = 10 in its full run, seeds 0-2, against 56.9 % with the
paper's tau'), so they last about as long as runs with perfect lines."""


def eval_cost(config: EvalJobConfig) -> float:
    """Expected core-seconds of an evaluation: loading and transferring the policy, about
    3 microseconds a step at perfect lines, fewer steps under target noise (unless tau' is by
    wall identity), and drawing the trajectories when asked (see docs/reproduce.md), scaled
    by :data:`MEASURED_EVAL_FACTOR`."""
    share = EVAL_STEP_SHARE.get(config.rho, 0.15)
    if config.tau_prime == "wall":
        share = TAU_BY_WALL_STEP_SHARE
    steps = config.runs * config.steps * share
    return 0.04 + MEASURED_EVAL_FACTOR * 3.1e-6 * steps + (0.4 if config.trajectories else 0.0)


def jobs_for(selected: list[Plan], scale: Scale, seeds: list[int]) -> list[Job]:
    """The train jobs of every series and the eval jobs, for every seed (duplicates merged)."""
    jobs: dict[str, Job] = {}
    for plan in selected:
        for seed in seeds:
            for series in plan.series:
                run = series_config(plan, series, seed)
                job = Job("train", train_job, run.model_dump(), seed, train_cost(run, plan.reading),
                          depends=() if run.init_from is None else (run.init_from,),
                          label=f"{plan.reading}: {plan.name} {series.label} seed {seed}")
                jobs.setdefault(job.key, job)
            for item in plan.evals:
                config = eval_config(plan, item, scale, seed)
                job = Job("eval", eval_job, config.model_dump(), seed, eval_cost(config),
                          depends=(config.source,),
                          label=f"{plan.reading}: {plan.name} {METHODS[item.method]} of "
                          f"{item.series} at "
                          f"{config.checkpoint} episodes in {item.world}, target rho "
                          f"{item.rho}" + ("" if item.tau_prime == "piece" else
                                           f", tau' by {item.tau_prime} (what-if)")
                          + f", seed {seed}")
                jobs.setdefault(job.key, job)
    return list(jobs.values())
