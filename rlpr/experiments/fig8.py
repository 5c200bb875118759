"""Fig. 8: Eq. (5) transfer of tabular policies (Section 5.2) to an unknown world.

- fig8: Eq. (5) policies from every checkpoint of a tabular run (Section 5.2: tabular
  sources), wandering in ``floor`` at rho = 1, 10, 20 and with perfect lines; Eq. (2) from the
  same checkpoints and ad-hoc GRLPR from the checkpoints of fig7's run at the same episodes.
- fig8-escape: fig8's Eq. (5) transfer to ``floor`` from every checkpoint of a tabular run
  trained with Section 5.3's escape actions (spin in place, back up; negatively rewarded), the
  remedy the paper suggests for dead ends; not one of the paper's experiments.
- eq5-office: the final Eq. (5) policy of fig8's tabular source wandering in ``office``, the
  world it was trained in, perfect lines and rho in {1, 10, 20}: what the transfer does where
  nothing is unknown but the landmarks it drops.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rlpr.experiments.claims import (
    Claim,
    by_checkpoint,
    correlation,
    noise,
    pooled,
    status,
    worst_checkpoint,
)
from rlpr.experiments.configs import METHODS
from rlpr.experiments.data import EvalResult, Stat, eval_results
from rlpr.experiments.figures import pyplot, save_both
from rlpr.experiments.plans import (
    SOURCE_WORLD,
    STRESS_WORLD,
    EvalItem,
    Experiment,
    Plan,
    Scale,
    Series,
    Setup,
)

TARGET_NOISE = (None, 1, 10, 20)
OUTLIER_RATE = 0.5  # [choice] a policy that collides in more than half its runs "fails"


def fig8_plan(setup: Setup) -> Plan:
    checkpoints = setup.scale.checkpoints
    last = checkpoints - 1  # trajectories: Eq. (5) at rho 1, 10, 20 (Fig. 8) and ad-hoc
    evals = [EvalItem(method, "tabular" if method != "adhoc" else "grlpr", i, rho, STRESS_WORLD,
                      i == last and (rho is not None if method == "vote" else
                                     method == "adhoc" and rho is None))
             for method in ("vote", "weighted", "adhoc")
             for i in range(checkpoints) for rho in TARGET_NOISE]
    return Plan("fig8", "Fig. 8: Eq. (5) transfer to floor from every checkpoint", (
        Series("tabular", setup.tabular(setup.source_rho)),
        Series("grlpr", setup.run(variant="split"))), tuple(evals), curves=False)


def escape_plan(setup: Setup) -> Plan:
    label = "tabular, escape actions"
    checkpoints = setup.scale.checkpoints
    return Plan(
        "fig8-escape", "Eq. (5) transfer to floor from every checkpoint of a source "
        "trained with Section 5.3's escape actions",
        (Series(label, setup.tabular(setup.source_rho, escape_actions=True)),),
        tuple(EvalItem("vote", label, i, rho, STRESS_WORLD,
                       i == checkpoints - 1 and rho in (None, 10))
              for i in range(checkpoints) for rho in TARGET_NOISE),
        curves=False)


def office_plan(setup: Setup) -> Plan:
    last = setup.scale.checkpoints - 1
    return Plan(
        "eq5-office", f"Eq. (5) transfer of fig8's source back into {SOURCE_WORLD}, its "
        "own training world (wander)",
        (Series("tabular", setup.tabular(setup.source_rho)),),
        tuple(EvalItem("vote", "tabular", last, rho, SOURCE_WORLD, rho is None)
              for rho in TARGET_NOISE), curves=False)


def fig8_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    results = eval_results(plan, scale, seeds, out)
    rows = []
    for rho, limit in ((None, 0.02), (1, 0.10), (10, 0.10), (20, 0.10)):
        worst, per = worst_checkpoint(results, rho)
        rows.append(Claim("fig8", f"Eq. (5) wander collisions in floor, target {noise(rho)}, "
                          "worst checkpoint (mean over seeds)",
                          "collision-free" if rho is None else "collisions rarely occur",
                          f"{worst.pct()} (all: {pooled(per)})", f"<= {limit:.0%}",
                          status(worst.mean <= limit, worst)))
    rows += _outliers(results)
    votes = [(float(r["conf"]), float(r["collision_rate"])) for item, r in results
             if item.method == "vote" and r.get("conf") is not None]
    corr = correlation(votes)
    rows.append(Claim("fig8", "Eq. (5): higher Conf(pi') performs better (correlation of Conf "
                      "with the collision rate over checkpoints, seeds, targets)",
                      "higher confidence, better", "n/a" if corr is None else f"{corr:+.2f}",
                      "< 0", status(None if corr is None else corr < 0)))
    adhoc = by_checkpoint(results, "adhoc", None, "collision_rate")
    if adhoc:
        first, last = (Stat.of(adhoc[c]) for c in (min(adhoc), max(adhoc)))
        rows.append(Claim("fig8", "ad-hoc GRLPR worse after longer training (collisions, "
                          "perfect target, first vs last checkpoint)", "tendency to get worse",
                          f"{first.pct()} -> {last.pct()}", "last > first",
                          status(last.mean > first.mean, first, last)))
    return rows


def _outliers(results: list[EvalResult]) -> list[Claim]:
    rows = []
    for method in METHODS:
        rates = [float(r["collision_rate"]) for item, r in results if item.method == method]
        bad = sum(rate > OUTLIER_RATE for rate in rates)
        expect_none = method == "vote"
        rows.append(Claim("fig8", f"{METHODS[method]}: outlier policies (collisions in more "
                          f"than {OUTLIER_RATE:.0%} of the runs) over checkpoints, seeds and "
                          "targets", "none" if expect_none else "some",
                          f"{bad} of {len(rates)}", "0" if expect_none else "> 0",
                          status((bad == 0) if expect_none else (bad > 0),
                                 Stat.of([float(bad)]) if rates else Stat.of([]))))
    return rows


def escape_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    """The issue's fig8 criteria applied to a source with escape actions: information, since
    the paper suggests the remedy but reports no numbers for it."""
    results = eval_results(plan, scale, seeds, out)
    rows = []
    for rho in TARGET_NOISE:
        worst, per = worst_checkpoint(results, rho)
        rows.append(Claim("fig8-escape", "Eq. (5) wander collisions in floor, source trained "
                          f"with escape actions, target {noise(rho)}, worst checkpoint (mean over "
                          "seeds)", "(not stated; Section 5.3 suggests the remedy)",
                          f"{worst.pct()} (all: {pooled(per)})", "-", "info"))
    return rows


def office_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    results = eval_results(plan, scale, seeds, out)
    rows = []
    for rho in TARGET_NOISE:
        rates = [float(r["collision_rate"]) for item, r in results
                 if item.method == "vote" and item.rho == rho]
        rows.append(Claim("eq5-office", "Eq. (5) wander collisions in office, the source's own "
                          f"training world, target {noise(rho)}, last checkpoint", "(not stated)",
                          Stat.of(rates).pct(), "-", "info"))
    return rows


def plot_fig8(results: list[EvalResult], folder: Path) -> list[Path]:
    targets = sorted({item.rho for item, _ in results}, key=lambda r: -1 if r is None else r)
    figure, axes = pyplot().subplots(1, len(targets), figsize=(3.4 * len(targets), 3.6),
                                     sharey=True, squeeze=False)
    for ax, rho in zip(axes[0], targets, strict=True):
        for i, method in enumerate(METHODS):
            per = by_checkpoint(results, method, rho, "collision_rate")
            if not per:
                continue
            x = np.array(sorted(per))
            values = [per[c] for c in x]
            ax.plot(x, [np.mean(v) for v in values], "o-", color=f"C{i}", label=METHODS[method],
                    ms=4)
            ax.fill_between(x, [min(v) for v in values], [max(v) for v in values],
                            color=f"C{i}", alpha=0.15, lw=0)
        ax.set_title("target: " + noise(rho), fontsize=9)
        ax.set_xlabel("checkpoint (training episodes)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("wander collision rate")
    axes[0][0].legend(fontsize=8)
    figure.suptitle("Fig. 8: policies from every checkpoint in floor; mean over seeds, "
                    "band: min-max", fontsize=10)
    figure.tight_layout()
    return save_both(figure, folder / "fig8-collisions")


def _files(plan: Plan, scale: Scale, seeds: list[int], out: Path, folder: Path) -> list[Path]:
    return plot_fig8(eval_results(plan, scale, seeds, out), folder)


EXPERIMENTS = (Experiment("fig8", fig8_plan, fig8_claims, _files),
               Experiment("fig8-escape", escape_plan, escape_claims),
               Experiment("eq5-office", office_plan, office_claims))
