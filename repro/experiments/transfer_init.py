"""Transfer-initialised learning (Section 5.2, end): goal-directed tabular learning in the
target world from scratch vs with unseen observations initialised at Q'(o', a), the Eq. (5)
transfer of conf's perfect-lines run; the initialised run depends on that source run of the
same seed."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from repro.claims import Claim, status
from repro.data import SMOOTH_BLOCKS, RunData, Stat, series_runs, smooth
from repro.experiment_worlds import OFFICE_LIKE
from repro.experiments.figures import plot_learning, save_both
from repro.experiments.tables import write_csv
from repro.plans import Experiment, Plan, Scale, Series, Setup

TRANSFER_SOURCE = "source (office, tabular)"  # fig8's: at the reading's transfer_source_rho
SCRATCH = "from scratch"
INITIALISED = "initialised from Q'"
EARLY_EPISODES = 2_000  # [choice] "early on": the first 2,000 episodes in the target world
SUCCESS_LEVEL = 0.8  # [choice] episodes to 80 % success (10-block moving mean)
JUMP_BLOCKS = 5  # [choice] jump-start over the first 5 test blocks too
TARGET_WORLD = OFFICE_LIKE[0]  # [choice] the unknown world of the goal-directed learning


def transfer_init_plan(setup: Setup) -> Plan:
    # both conditions are the same run config in the target world (with its goal); the
    # initialised one names the source run's key per seed (Series.init_from)
    in_target = setup.tabular(world=TARGET_WORLD, episodes=setup.scale.transfer_episodes)
    return Plan(
        "transfer-init", f"Goal-directed learning in {TARGET_WORLD}: from scratch vs "
        "initialised from the Eq. (5) transfer Q' (tabular, split)", (
            Series(TRANSFER_SOURCE, setup.tabular(setup.source_rho)),
            Series(SCRATCH, in_target),
            Series(INITIALISED, in_target, init_from=TRANSFER_SOURCE)), curves=False)


@dataclass(frozen=True)
class LearningNumbers:
    """The early-learning numbers of one run in the target world."""

    first_block: float  # test success of the first test block
    first_blocks: float  # mean test success of the first JUMP_BLOCKS test blocks
    early_success: float  # mean test success over the first EARLY_EPISODES episodes
    early_collision: float
    to_level: int | None  # episodes at the first block whose moving mean reaches 80 %; None


def learning_numbers(run: RunData) -> LearningNumbers:
    early = run.episodes <= EARLY_EPISODES
    reached = np.flatnonzero(smooth(run.success) >= SUCCESS_LEVEL)
    return LearningNumbers(float(run.success[0]), float(run.success[:JUMP_BLOCKS].mean()),
                           float(run.success[early].mean()), float(run.collision[early].mean()),
                           int(run.episodes[reached[0]]) if reached.size else None)


def transfer_init_numbers(plan: Plan, seeds: list[int], out: Path
                          ) -> dict[str, dict[int, LearningNumbers]]:
    """Per condition (from scratch, initialised) and seed, for the runs that finished."""
    return {label: {r.seed: learning_numbers(r) for r in series_runs(plan, label, seeds, out)
                    if r.success.size}
            for label in (SCRATCH, INITIALISED)}


def _episodes_to_level(numbers: dict[int, LearningNumbers]) -> str:
    reached = [n.to_level for n in numbers.values() if n.to_level is not None]
    if not numbers:
        return "n/a"
    if not reached:
        return "not reached"
    text = Stat.of([float(e) for e in reached]).num(0)
    missed = len(numbers) - len(reached)
    return text + (f", not reached in {missed} of {len(numbers)} seeds" if missed else "")


def _paired(numbers: dict[str, dict[int, LearningNumbers]], field: str) -> Stat:
    """init minus scratch of ``field``, per seed that has both."""
    scratch, init = numbers[SCRATCH], numbers[INITIALISED]
    return Stat.of([getattr(init[s], field) - getattr(scratch[s], field)
                    for s in sorted(set(scratch) & set(init))])


def _mean_of(numbers: dict[int, LearningNumbers], field: str) -> Stat:
    return Stat.of([float(getattr(n, field)) for n in numbers.values()])


def transfer_init_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    numbers = transfer_init_numbers(plan, seeds, out)
    scratch, init = numbers[SCRATCH], numbers[INITIALISED]
    early = min(EARLY_EPISODES, scale.transfer_episodes)
    where = TARGET_WORLD
    rows = []
    for field, what in (("first_block", "the first test block (after 100 episodes)"),
                        ("first_blocks", f"the first {JUMP_BLOCKS} test blocks")):
        diff = _paired(numbers, field)
        rows.append(Claim("transfer-init", f"jump-start in {where}: test success of {what}, "
                          "initialised minus from scratch", "(not stated)",
                          f"{diff.num()} (initialised {_mean_of(init, field).pct()}, from "
                          f"scratch {_mean_of(scratch, field).pct()})", "-", "info"))
    rows.append(Claim("transfer-init", f"episodes to {SUCCESS_LEVEL:.0%} test success in {where} "
                      f"({SMOOTH_BLOCKS}-block moving mean)", "(not stated)",
                      f"initialised {_episodes_to_level(init)}; from scratch "
                      f"{_episodes_to_level(scratch)}", "-", "info"))
    gain, init_early, scratch_early = (_paired(numbers, "early_success"),
                                       _mean_of(init, "early_success"),
                                       _mean_of(scratch, "early_success"))
    rows.append(Claim("transfer-init", f"transfer-initialised learning beats learning from "
                      f"scratch early on (mean test success over the first {early:,} episodes "
                      f"in {where})", "Q' gives \"a good general navigation behaviour from "
                      "scratch\" as a basis for new goal-directed tasks",
                      f"initialised {init_early.pct()}, from scratch {scratch_early.pct()} "
                      f"(difference {gain.num()})", "initialised > from scratch",
                      status(init_early.mean > scratch_early.mean, init_early, scratch_early)))
    rows.append(Claim("transfer-init", f"test collisions over the first {early:,} episodes in "
                      f"{where}", "(not stated)",
                      f"initialised {_mean_of(init, 'early_collision').pct()}, from scratch "
                      f"{_mean_of(scratch, 'early_collision').pct()}", "-", "info"))
    return rows


def write_transfer_init_csv(plan: Plan, seeds: list[int], out: Path, folder: Path) -> Path:
    """One row per (condition, seed): the early-learning numbers and the run's key."""
    rows: list[list[object]] = []
    for label in (SCRATCH, INITIALISED):
        for r in series_runs(plan, label, seeds, out):
            if not r.success.size:
                continue
            n = learning_numbers(r)
            rows.append([label, r.seed, r.key, n.first_block, n.first_blocks,
                         n.early_success, n.early_collision,
                         "not reached" if n.to_level is None else n.to_level,
                         r.summary["final_success_rate"], r.summary["final_collision_rate"],
                         r.summary.get("init_from", ""), r.summary.get("init_conf", "")])
    return write_csv(folder / f"{plan.name}.csv",
                     ["condition", "seed", "key", "first_block_success",
                      f"first_{JUMP_BLOCKS}_blocks_success",
                      f"mean_success_first_{EARLY_EPISODES}_episodes",
                      f"mean_collision_first_{EARLY_EPISODES}_episodes",
                      f"episodes_to_{round(SUCCESS_LEVEL * 100)}pct", "final_success_rate",
                      "final_collision_rate", "init_from", "init_conf"], rows)


def plot_transfer_init(plan: Plan, seeds: list[int], out: Path, folder: Path) -> list[Path]:
    """The two conditions in the target world overlaid: test success and collisions."""
    figure, axes = plot_learning(plan, seeds, out, [SCRATCH, INITIALISED],
                                 f"training episodes in {TARGET_WORLD}",
                                 f"; dotted: {EARLY_EPISODES:,} episodes")
    for ax in axes:
        ax.axvline(EARLY_EPISODES, color="0.5", ls=":", lw=1)
    axes[0].axhline(SUCCESS_LEVEL, color="0.5", ls="--", lw=0.8)
    figure.tight_layout()
    return save_both(figure, folder / f"{plan.name}-curves")


def _files(plan: Plan, scale: Scale, seeds: list[int], out: Path, folder: Path) -> list[Path]:
    return [write_transfer_init_csv(plan, seeds, out, folder),
            *plot_transfer_init(plan, seeds, out, folder)]


EXPERIMENTS = (Experiment("transfer-init", transfer_init_plan, transfer_init_claims, _files),)
