"""eq5-cause: why Eq. (5) policies collide under target line noise, measured by a what-if.

tau'(R_i) (Eq. (1)) is set when one detected piece crosses the border between R(i+1) and R(i).
Under the hole noise of Section 4.1 a set bit turns off exactly when a hole covers that
crossing point, so its chance is the share of wall the holes cover, (rho + 1) / 2 holes of
0.2 m per 5 m (``repro.diagnostics.hole_cover``: 22 % at rho = 10, 42 % at rho = 20), whatever
the region layout. Two measurements test this as the cause of fig8's collisions at target
noise:

- the what-if: the final Eq. (5) policy of fig8's tabular source (the same run) wandering in
  the office-like targets at target rho = 10, once with tau' as the paper computes it (these
  are fig8's own evaluations, shared) and once with tau' **by wall identity**
  (``rlpr.regions.TauPrime`` ``"wall"``, [choice] not the paper's: set when the pieces of one
  wall together meet both regions, so holes no longer turn it off). Nothing else changes: the
  policy, its source, the starts, the simulator and its noise;
- a Monte Carlo at random poses of ``office`` and the office-like targets
  (``repro.diagnostics.tau_prime_losses``): the share of the tau' bits set with perfect lines
  that holes turn off at rho = 10 and 20, beside the formula, for both ways of computing tau'.

Neither is one of the paper's experiments: the rows are information, the cause of fig8's
differences in ``repro/report/causes.py`` quotes them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from repro.claims import Claim, status
from repro.data import EvalResult, Stat, eval_results
from repro.diagnostics import TauPrimeLoss, hole_cover, tau_prime_losses
from repro.experiment_worlds import OFFICE_LIKE, SOURCE_WORLD
from repro.experiments.figures import pyplot, save_both
from repro.plans import EvalItem, Experiment, Plan, Scale, Series, Setup
from rlpr.readings import get_reading
from rlpr.regions import TAU_PRIME_MODES, TauPrime
from sim.loading import load_world

TARGET_RHO = 10  # the target noise of the what-if (fig8's rows at rho = 10)
LOSS_RHOS = (10, 20)  # the noise levels of the Monte Carlo
LOSS_WORLDS = (SOURCE_WORLD, *OFFICE_LIKE)
LOSS_SAMPLES = 4000  # [choice] random poses per world and noise level (~20,000 set tau' bits)
LOSS_TOLERANCE = 0.03  # [choice] measured share within 3 points of the formula
PICTURED = OFFICE_LIKE[0]  # fig8's pictured target, where it draws the rho = 10 trajectories
MODE_NAMES: dict[TauPrime, str] = {"piece": "tau' as in the paper (one piece, Eq. (1))",
                                   "wall": "tau' by wall (what-if, not the paper's)"}


def cause_plan(setup: Setup) -> Plan:
    """fig8's tabular source (shared) and its last checkpoint's Eq. (5) policy at target
    rho = 10 in every office-like target, tau' both ways; trajectories in fig8's pictured
    target, as fig8 draws them (so the paper-mode evaluations are fig8's own jobs)."""
    last = setup.scale.checkpoints - 1
    return Plan(
        "eq5-cause", f"Eq. (5) at target rho = {TARGET_RHO} with tau' as in the paper and by "
        "wall identity (a what-if): do the holes' tau' flips cause the collisions?",
        (Series("tabular", setup.tabular(setup.source_rho)),),
        tuple(EvalItem("vote", "tabular", last, TARGET_RHO, world, world == PICTURED,
                       tau_prime=mode)
              for world in OFFICE_LIKE for mode in TAU_PRIME_MODES), curves=False)


def rates(results: list[EvalResult], world: str | None = None) -> dict[TauPrime, Stat]:
    """The collision rates over seeds of each tau' mode, in ``world`` (None: every world)."""
    return {mode: Stat.of([float(r["collision_rate"]) for item, r in results
                           if item.tau_prime == mode and world in (None, item.world)])
            for mode in TAU_PRIME_MODES}


def losses(reading: str) -> dict[int, list[TauPrimeLoss]]:
    """The Monte Carlo of every world at each noise level of :data:`LOSS_RHOS`, under the
    named reading's simulator and near depth, split regions (the Eq. (5) sources')."""
    values = get_reading(reading)
    return {rho: [tau_prime_losses(load_world(world), values.sim(rho=rho),
                                   near_depth=values.near_depth, samples=LOSS_SAMPLES)
                  for world in LOSS_WORLDS] for rho in LOSS_RHOS}


def loss_text(found: list[TauPrimeLoss], mode: TauPrime = "piece") -> str:
    """``office 21.8%, loop 22.5%, ...``: the share of set tau' bits holes turn off."""
    return ", ".join(f"{x.world} {x.off_by_piece if mode == 'piece' else x.off_by_wall:.1%}"
                     for x in found)


def cause_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    results = eval_results(plan, scale, seeds, out)
    rows = []
    for world in (*OFFICE_LIKE, None):
        rate = rates(results, world)
        where = world or f"the office-like targets ({', '.join(OFFICE_LIKE)})"
        rows.append(Claim(
            "eq5-cause", f"Eq. (5) wander collisions in {where}, target rho = {TARGET_RHO}, last "
            "checkpoint: tau' as in the paper vs tau' by wall identity (what-if, not the "
            "paper's)", "collisions rarely occur",
            f"{rate['piece'].pct()} vs {rate['wall'].pct()}", "-", "info"))
    sim = get_reading(plan.reading).sim
    for rho, found in losses(plan.reading).items():
        cover = hole_cover(sim(rho=rho))
        shares = [x.off_by_piece for x in found]
        formula = "n/a" if cover is None else f"{cover:.0%}"
        ok = None if cover is None else all(abs(s - cover) <= LOSS_TOLERANCE for s in shares)
        rows.append(Claim(
            "eq5-cause", f"share of the tau' bits set with perfect lines that holes turn off "
            f"at rho = {rho} ({LOSS_SAMPLES} random poses per world, split regions), against "
            "the share of wall the holes cover, (rho + 1) / 2 x hole width / 5 m",
            "\"tau' delivers a wrong result only if the hole is exactly at one of the region "
            "boundaries\"",
            f"{loss_text(found)} (formula {formula}); by wall: {loss_text(found, 'wall')}",
            f"within {LOSS_TOLERANCE * 100:.0f} points of {formula}",
            "info" if ok is None else status(ok, Stat.of(shares))))
    return rows


def plot_cause(results: list[EvalResult], folder: Path) -> list[Path]:
    """Collision rate per office-like target, tau' both ways (mean over seeds, bar min-max)."""
    figure, ax = pyplot().subplots(figsize=(6.5, 3.6))
    x = np.arange(len(OFFICE_LIKE))
    for i, mode in enumerate(TAU_PRIME_MODES):
        stats = [rates(results, world)[mode] for world in OFFICE_LIKE]
        means = np.array([s.mean if s.count else np.nan for s in stats])
        spread = np.array([[s.mean - s.low, s.high - s.mean] if s.count else [0.0, 0.0]
                           for s in stats]).T
        ax.bar(x + (i - 0.5) * 0.38, means, 0.38, yerr=spread, capsize=3, color=f"C{i}",
               label=MODE_NAMES[mode])
    ax.set_xticks(x, OFFICE_LIKE)
    ax.set_ylim(0, 1)
    ax.set_ylabel("wander collision rate")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Eq. (5), last checkpoint, target rho = {TARGET_RHO}: mean over seeds, "
                 "bar: min-max", fontsize=9)
    figure.tight_layout()
    return save_both(figure, folder / "eq5-cause-collisions")


def _files(plan: Plan, scale: Scale, seeds: list[int], out: Path, folder: Path) -> list[Path]:
    return plot_cause(eval_results(plan, scale, seeds, out), folder)


EXPERIMENTS = (Experiment("eq5-cause", cause_plan, cause_claims, _files),)
