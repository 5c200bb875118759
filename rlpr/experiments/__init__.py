"""The paper's experiments (``rlpr-lab reproduce``): which runs, which evaluations, the jobs.

Every run is defined by its config alone (world, :class:`~rlpr.training.TrainConfig` without
the seed, checkpoints, Conf interval); its key hashes that config and the seed, so experiments
that need the same run share it (fig5's rho = 20 run is fig5-prolong's "without", fig7's
GRLPR run with perfect lines is fig8's ad-hoc source, conf's tabular run with perfect lines is
fig8's Eq. (5) / Eq. (2) source). ``docs/reproduce.md`` describes each experiment.

- fig5: GRLPR, Eq. (1), perfect lines and rho in {1, 10, 20} (Section 4.1, Fig. 5 top).
- fig5-prolong: rho = 20 with and without prolongation 0.05 m, rho = 1 for reference, and
  prolongation 0.10 m (half a hole: every hole closes).
- fig6: GRLPR, Eq. (1), perfect lines, sigma in {95, 85, 60, 40, 20} %.
- fig7: GRLPR, split regions (Section 5 uses them), trained with perfect lines and at
  rho = 10, run as they are (ad-hoc transfer) in ``floor``, wander mode.
- fig8: Eq. (5) policies from every checkpoint of a tabular run (Section 5.2: tabular
  sources), wandering in ``floor`` at rho = 1, 10, 20 and with perfect lines; Eq. (2) from the
  same checkpoints and ad-hoc GRLPR from the checkpoints of fig7's run at the same episodes.
- fig8-escape: fig8's Eq. (5) transfer to ``floor`` from every checkpoint of a tabular run
  trained with Section 5.3's escape actions (spin in place, back up; negatively rewarded), the
  remedy the paper suggests for dead ends; not one of the paper's experiments.
- eq5-office: the final Eq. (5) policy of fig8's tabular source wandering in ``office``, the
  world it was trained in, perfect lines and rho in {1, 10, 20}: what the transfer does where
  nothing is unknown but the landmarks it drops.
- conf: Conf(pi') of the Eq. (5) transfer during tabular training, perfect lines vs rho = 10.
- transfer-init: goal-directed tabular learning in ``floor`` from scratch vs with unseen
  observations initialised at Q'(o', a), the Eq. (5) transfer of conf's perfect-lines run
  (Section 5.2, end); the initialised run depends on that source run of the same seed.
"""

from __future__ import annotations

import csv
import io
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rlpr.runs import read_curves
from rlpr.sweep import (
    METHODS,
    TARGET_WORLD,
    EvalJobConfig,
    Job,
    RunConfig,
    checkpoint_episodes,
    eval_job,
    job_dir,
    job_key,
    read_conf,
    read_done,
    train_job,
)
from sim.atomic import atomic_write_bytes

SMOOTH_BLOCKS = 10  # moving mean of the learning curves, per seed, in the figures
EXPERIMENTS = ("fig5", "fig5-prolong", "fig6", "fig7", "fig8", "fig8-escape", "eq5-office",
               "conf", "transfer-init")
SOURCE_WORLD = "office"  # the training world of every source run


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
    trajectories_seed0: bool = False
    world: str = TARGET_WORLD  # where the policy is evaluated


@dataclass(frozen=True)
class Plan:
    """An experiment: the runs whose curves it shows and the evaluations it makes."""

    name: str
    title: str
    series: tuple[Series, ...]
    evals: tuple[EvalItem, ...] = ()
    curves: bool = True  # show learning curves of the series


def run_config(scale: Scale, *, variant: str = "eq1", grlpr: bool = True, rho: int | None = None,
               prolongation: float = 0.0, sigma: float = 1.0, world: str = SOURCE_WORLD,
               episodes: int | None = None, escape_actions: bool = False) -> RunConfig:
    from rlpr.qlambda import LearnConfig
    from rlpr.training import TrainConfig
    from sim.config import SimConfig

    train = TrainConfig(episodes=scale.episodes if episodes is None else episodes,
                        variant=variant,
                        sim=SimConfig(rho=rho, prolongation=prolongation, sigma=sigma,
                                      escape_actions=escape_actions),
                        learn=LearnConfig(grlpr=grlpr)).model_dump(mode="json")
    del train["seed"]
    return RunConfig(world=world, train=train, checkpoints=scale.checkpoints,
                     conf_every=scale.conf_every)


def plans(scale: Scale) -> dict[str, Plan]:
    """Every experiment at ``scale``."""
    eq1 = {str(r): run_config(scale, rho=r) for r in (None, 1, 10, 20)}
    prolonged = run_config(scale, rho=20, prolongation=0.05)
    grlpr_split = {str(r): run_config(scale, variant="split", rho=r) for r in (None, 10)}
    tabular = {str(r): run_config(scale, variant="split", grlpr=False, rho=r) for r in (None, 10)}
    escaping = run_config(scale, variant="split", grlpr=False, escape_actions=True)
    last = scale.checkpoints - 1  # trajectories: Eq. (5) at rho 1, 10, 20 (Fig. 8) and ad-hoc
    fig8_evals = [EvalItem(method, "tabular" if method != "adhoc" else "grlpr", i, rho,
                           i == last and (rho is not None if method == "vote" else
                                          method == "adhoc" and rho is None))
                  for method in ("vote", "weighted", "adhoc")
                  for i in range(scale.checkpoints) for rho in (None, 1, 10, 20)]
    # transfer-init: both conditions are the same run config in floor (with its goal); the
    # initialised one names the source run's key per seed (Series.init_from)
    in_target = run_config(scale, variant="split", grlpr=False, world=TARGET_WORLD,
                           episodes=scale.transfer_episodes)
    return {
        "fig5": Plan("fig5", "Fig. 5 (top): learning with line detection noise rho", (
            Series("perfect lines", eq1["None"]), Series("rho = 1", eq1["1"]),
            Series("rho = 10", eq1["10"]), Series("rho = 20", eq1["20"]))),
        "fig5-prolong": Plan("fig5-prolong", "Fig. 5 (bottom): prolongation at rho = 20", (
            Series("rho = 20", eq1["20"]), Series("rho = 20, prolongation 5 cm", prolonged),
            Series("rho = 1", eq1["1"]),
            # half a hole's width: every 20 cm hole closes (the paper: "a few centimetres")
            Series("rho = 20, prolongation 10 cm", run_config(scale, rho=20, prolongation=0.1)))),
        "fig6": Plan("fig6", "Fig. 6: learning with unreliable landmarks sigma", tuple(
            Series(f"sigma = {round(s * 100)} %", run_config(scale, sigma=s))
            for s in (0.95, 0.85, 0.60, 0.40, 0.20))),
        "fig7": Plan("fig7", "Fig. 7: ad-hoc transfer of GRLPR policies to floor", (
            Series("perfect lines", grlpr_split["None"]), Series("rho = 10", grlpr_split["10"])),
            (EvalItem("adhoc", "perfect lines", -1, None, True),
             EvalItem("adhoc", "rho = 10", -1, None, True))),
        "fig8": Plan("fig8", "Fig. 8: Eq. (5) transfer to floor from every checkpoint", (
            Series("tabular", tabular["None"]), Series("grlpr", grlpr_split["None"])),
            tuple(fig8_evals), curves=False),
        "fig8-escape": Plan(
            "fig8-escape", "Eq. (5) transfer to floor from every checkpoint of a source "
            "trained with Section 5.3's escape actions", (Series("tabular, escape actions",
                                                           escaping),),
            tuple(EvalItem("vote", "tabular, escape actions", i, rho,
                           i == last and rho in (None, 10))
                  for i in range(scale.checkpoints) for rho in (None, 1, 10, 20)),
            curves=False),
        "eq5-office": Plan(
            "eq5-office", f"Eq. (5) transfer of fig8's source back into {SOURCE_WORLD}, its "
            "own training world (wander)", (Series("tabular", tabular["None"]),),
            tuple(EvalItem("vote", "tabular", last, rho, rho is None, world=SOURCE_WORLD)
                  for rho in (None, 1, 10, 20)), curves=False),
        "conf": Plan("conf", "Conf(pi') of the Eq. (5) transfer during training (tabular)", (
            Series("perfect lines", tabular["None"]), Series("rho = 10", tabular["10"]))),
        "transfer-init": Plan(
            "transfer-init", f"Goal-directed learning in {TARGET_WORLD}: from scratch vs "
            "initialised from the Eq. (5) transfer Q' (tabular, split)", (
                Series(TRANSFER_SOURCE, tabular["None"]), Series(SCRATCH, in_target),
                Series(INITIALISED, in_target, init_from=TRANSFER_SOURCE)), curves=False),
    }


TRANSFER_SOURCE = "source (office, tabular, perfect lines)"  # conf's perfect-lines run
SCRATCH = "from scratch"
INITIALISED = "initialised from Q'"


def series_config(plan: Plan, series: Series, seed: int) -> RunConfig:
    """The run config of ``series`` for ``seed``; with ``init_from`` it names the source key."""
    if series.init_from is None:
        return series.run
    source = next(s for s in plan.series if s.label == series.init_from)
    key = job_key("train", series_config(plan, source, seed).model_dump(), seed)
    return series.run.model_copy(update={"init_from": key})


def series_key(plan: Plan, series: Series, seed: int) -> str:
    return job_key("train", series_config(plan, series, seed).model_dump(), seed)


# --- jobs --------------------------------------------------------------------------------------


def train_cost(run: RunConfig) -> float:
    """Expected core-seconds (measured on the 2-core machine, see docs/reproduce.md)."""
    sim, learn = run.train["sim"], run.train["learn"]
    rho = sim["rho"]
    per_1000 = 0.75 if learn["grlpr"] else 0.4
    if rho is not None:
        per_1000 *= 1.0 + 0.07 * rho if learn["grlpr"] else 0.5
    if sim["sigma"] < 1:
        per_1000 *= 1.0 + 0.6 * (1 - sim["sigma"])
    if run.init_from is not None:  # transfer-init in floor: few collisions, long episodes
        per_1000 *= 5.5
    return per_1000 * run.train["episodes"] / 1000 + 2.0


def eval_cost(config: EvalJobConfig) -> float:
    noise = 1.0 if config.rho is None else 1.0 + config.rho / 10
    return config.runs * config.steps / 40_000 * noise + (2.0 if config.trajectories else 0.3)


def eval_config(plan: Plan, item: EvalItem, scale: Scale, seed: int) -> EvalJobConfig:
    series = next(s for s in plan.series if s.label == item.series)
    run = series.run
    marks = checkpoint_episodes(run.train["episodes"], run.train["test_every"], run.checkpoints)
    return EvalJobConfig(source=series_key(plan, series, seed),
                         checkpoint=marks[item.checkpoint_index], method=item.method,
                         world=item.world, rho=item.rho, runs=scale.eval_runs,
                         steps=scale.eval_steps,
                         trajectories=item.trajectories_seed0 and seed == 0)


def jobs_for(selected: list[Plan], scale: Scale, seeds: list[int]) -> list[Job]:
    """The train jobs of every series and the eval jobs, for every seed (duplicates merged)."""
    jobs: dict[str, Job] = {}
    for plan in selected:
        for seed in seeds:
            for series in plan.series:
                run = series_config(plan, series, seed)
                job = Job("train", train_job, run.model_dump(), seed, train_cost(run),
                          depends=() if run.init_from is None else (run.init_from,),
                          label=f"{plan.name} {series.label} seed {seed}")
                jobs.setdefault(job.key, job)
            for item in plan.evals:
                config = eval_config(plan, item, scale, seed)
                job = Job("eval", eval_job, config.model_dump(), seed, eval_cost(config),
                          depends=(config.source,),
                          label=f"{plan.name} {METHODS[item.method]} of {item.series} at "
                          f"{config.checkpoint} episodes in {item.world}, target rho "
                          f"{item.rho}, seed {seed}")
                jobs.setdefault(job.key, job)
    return list(jobs.values())


# --- reading what the jobs wrote ------------------------------------------------------------


@dataclass(frozen=True)
class RunData:
    seed: int
    key: str
    summary: dict[str, Any]
    episodes: np.ndarray  # (blocks,)
    success: np.ndarray
    collision: np.ndarray
    conf: list[dict[str, Any]]


@dataclass(frozen=True)
class Stat:
    """Mean and min-max of one number over seeds."""

    mean: float
    low: float
    high: float
    count: int

    @staticmethod
    def of(values: list[float]) -> Stat:
        if not values:
            return Stat(float("nan"), float("nan"), float("nan"), 0)
        data = np.asarray(values, dtype=np.float64)
        return Stat(float(data.mean()), float(data.min()), float(data.max()), len(values))

    def pct(self) -> str:
        if self.count == 0:
            return "n/a"
        spread = f" ({self.low:.0%}-{self.high:.0%})" if self.count > 1 else ""
        return f"{self.mean:.1%}{spread}"

    def num(self, digits: int = 3) -> str:
        if self.count == 0:
            return "n/a"
        spread = f" ({self.low:.{digits}f}-{self.high:.{digits}f})" if self.count > 1 else ""
        return f"{self.mean:.{digits}f}{spread}"


# --- reading the jobs' files -------------------------------------------------------------------


def is_complete(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> bool:
    """Every job of ``plan`` for ``seeds`` has its ``done.json``."""
    for seed in seeds:
        for series in plan.series:
            if read_done(out, "train", series_key(plan, series, seed)) is None:
                return False
        for item in plan.evals:
            config = eval_config(plan, item, scale, seed).model_dump()
            if read_done(out, "eval", job_key("eval", config, seed)) is None:
                return False
    return True


def series_runs(plan: Plan, label: str, seeds: list[int], out: Path) -> list[RunData]:
    series = next(s for s in plan.series if s.label == label)
    found = []
    for seed in seeds:
        key = series_key(plan, series, seed)
        done = read_done(out, "train", key)
        if done is None:
            continue
        folder = job_dir(out, "train", key)
        blocks = read_curves(folder / "curves.csv")
        found.append(RunData(
            seed, key, done, np.array([b.episode for b in blocks]),
            np.array([b.success_rate for b in blocks]),
            np.array([b.collision_rate for b in blocks]), read_conf(folder / "conf.csv")))
    return found


def eval_results(plan: Plan, scale: Scale, seeds: list[int], out: Path
                 ) -> list[tuple[Any, dict[str, Any]]]:
    """(EvalItem, result) for every evaluation of ``plan`` that finished."""
    found = []
    for item in plan.evals:
        for seed in seeds:
            config = eval_config(plan, item, scale, seed).model_dump()
            done = read_done(out, "eval", job_key("eval", config, seed))
            if done is not None:
                found.append((item, done))
    return found


def final(runs: list[RunData], key: str) -> Stat:
    return Stat.of([float(r.summary[key]) for r in runs])


def mean_over_training(runs: list[RunData]) -> Stat:
    """Mean test success over all test blocks: the area under the learning curve."""
    return Stat.of([float(r.success.mean()) for r in runs if r.success.size])


def last_conf(runs: list[RunData], index: int = -1) -> Stat:
    return Stat.of([float(r.conf[index]["conf_vote"]) for r in runs if r.conf])


def checkpoints_of(plan: Plan, label: str) -> list[int]:
    run = next(s.run for s in plan.series if s.label == label)
    return checkpoint_episodes(run.train["episodes"], run.train["test_every"], run.checkpoints)


def smooth(values: np.ndarray, window: int = SMOOTH_BLOCKS) -> np.ndarray:
    """Moving mean over the last ``window`` blocks (shorter at the start)."""
    sums = np.cumsum(np.concatenate([[0.0], values]))
    idx = np.arange(1, values.size + 1)
    start = np.maximum(0, idx - window)
    return (sums[idx] - sums[start]) / (idx - start)


# --- per-experiment tables -----------------------------------------------------------------


def copy_trajectories(results: list[tuple[Any, dict[str, Any]]], out: Path, folder: Path,
                      name: str) -> list[Path]:
    """Copy the trajectory pictures of the evaluations that drew them into ``folder``."""
    copied = []
    for item, result in results:
        source = job_dir(out, "eval", result["key"])
        for suffix in (".png", ".svg"):
            picture = source / f"trajectories{suffix}"
            if picture.is_file():
                tag = "perfect" if item.rho is None else f"rho{item.rho}"
                series = re.sub(r"[^A-Za-z0-9-]", "", item.series)  # a safe file name
                target = folder / f"{name}-trajectories-{item.method}-{series}-{tag}{suffix}"
                atomic_write_bytes(target, picture.read_bytes())
                copied.append(target)
    return copied


def write_runs_csv(plan: Plan, seeds: list[int], out: Path, folder: Path) -> Path:
    """One row per (series, seed): the run's key and headline numbers."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["series", "seed", "key", "final_success_rate", "final_collision_rate",
                     "mean_success_over_training", "final_conf_vote", "episodes",
                     "seconds", "curves"])
    for series in plan.series:
        for r in series_runs(plan, series.label, seeds, out):
            writer.writerow([series.label, r.seed, r.key, r.summary["final_success_rate"],
                             r.summary["final_collision_rate"], float(r.success.mean()),
                             r.conf[-1]["conf_vote"] if r.conf else "", r.summary["episodes"],
                             r.summary["seconds"], f"runs/{r.key}/curves.csv"])
    path = folder / f"{plan.name}-runs.csv"
    atomic_write_bytes(path, text.getvalue().encode())
    return path


EVAL_COLUMNS = ("collision_rate", "mean_clearance", "middle_band_share", "mean_distance",
                "mean_steps", "conf")


def write_evals_csv(plan: Plan, results: list[tuple[Any, dict[str, Any]]], folder: Path) -> Path:
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["method", "source", "checkpoint", "world", "target_rho", "seed",
                     *EVAL_COLUMNS, "key"])
    for item, r in results:
        writer.writerow([METHODS[item.method], item.series, r["checkpoint"], item.world,
                         "" if item.rho is None else item.rho, r["seed"],
                         *(("" if r.get(c) is None else r[c]) for c in EVAL_COLUMNS), r["key"]])
    path = folder / f"{plan.name}-evals.csv"
    atomic_write_bytes(path, text.getvalue().encode())
    return path
