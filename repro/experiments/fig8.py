"""Fig. 8: Eq. (5) transfer of tabular policies (Section 5.2) to worlds the source never saw.

- fig8: Eq. (5) policies from every checkpoint of a tabular run (Section 5.2: tabular
  sources, trained at the reading's ``transfer_source_rho``), wandering in the office-like
  targets (``loop``, ``wing``, ``annex``) and the stress world ``floor`` at rho = 1, 10, 20 and
  with perfect lines; Eq. (2) from the same checkpoints and ad-hoc GRLPR from the checkpoints
  of fig7's run at the same episodes. The criteria are judged in the office-like targets;
  ``floor`` (Section 5.3's hard cases) is reported, not judged.
- fig8-escape: fig8's Eq. (5) transfer from every checkpoint of a tabular run trained with
  Section 5.3's escape actions (spin in place, back up; negatively rewarded), the remedy the
  paper suggests for dead ends; not one of the paper's experiments.
- eq5-office: the final Eq. (5) policy of fig8's tabular source wandering in ``office``, the
  world it was trained in, perfect lines and rho in {1, 10, 20}: what the transfer does where
  nothing is unknown but the landmarks it drops.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from repro.claims import (
    Claim,
    by_checkpoint,
    correlation,
    correlation_within,
    in_worlds,
    noise,
    status,
    worst_checkpoint,
)
from repro.configs import METHODS
from repro.data import EvalResult, Stat, eval_results
from repro.experiment_worlds import OFFICE_LIKE, SOURCE_WORLD, STRESS_WORLD, TARGETS
from repro.experiments.figures import pyplot, save_both
from repro.plans import EvalItem, Experiment, Plan, Scale, Series, Setup

TARGET_NOISE = (None, 1, 10, 20)
LIMITS = {None: 0.02, 1: 0.10, 10: 0.10, 20: 0.10}  # the targets for Eq. (5)
OUTLIER_RATE = 0.5  # [choice] a policy that collides in more than half its runs "fails"
PICTURED = OFFICE_LIKE[0]  # the office-like target whose trajectories the report shows
STRESS = "(stress world: Section 5.3's hard cases; reported, not judged)"


def _pictured(method: str, world: str, rho: int | None) -> bool:
    """The few trajectory pictures of the report: Eq. (5) in the pictured target with perfect
    lines and at rho = 10 and in floor with perfect lines; ad-hoc GRLPR in the pictured target."""
    if method == "vote":
        return (world == PICTURED and rho in (None, 10)) or (world == STRESS_WORLD and
                                                             rho is None)
    return method == "adhoc" and world == PICTURED and rho is None


def fig8_plan(setup: Setup) -> Plan:
    last = setup.scale.checkpoints - 1
    evals = [EvalItem(method, "tabular" if method != "adhoc" else "grlpr", i, rho, world,
                      i == last and _pictured(method, world, rho))
             for method in METHODS for world in TARGETS
             for i in range(setup.scale.checkpoints) for rho in TARGET_NOISE]
    return Plan("fig8", "Fig. 8: Eq. (5) transfer to unknown worlds from every checkpoint", (
        Series("tabular", setup.tabular(setup.source_rho)),
        Series("grlpr", setup.run(variant="split"))), tuple(evals), curves=False)


def escape_plan(setup: Setup) -> Plan:
    label = "tabular, escape actions"
    last = setup.scale.checkpoints - 1
    return Plan(
        "fig8-escape", "Eq. (5) transfer to unknown worlds from every checkpoint of a source "
        "trained with Section 5.3's escape actions",
        (Series(label, setup.tabular(setup.source_rho, escape_actions=True)),),
        tuple(EvalItem("vote", label, i, rho, world,
                       i == last and rho is None and world in (PICTURED, STRESS_WORLD))
              for world in TARGETS for i in range(setup.scale.checkpoints)
              for rho in TARGET_NOISE),
        curves=False)


def office_plan(setup: Setup) -> Plan:
    last = setup.scale.checkpoints - 1
    return Plan(
        "eq5-office", f"Eq. (5) transfer of fig8's source back into {SOURCE_WORLD}, its "
        "own training world (wander)",
        (Series("tabular", setup.tabular(setup.source_rho)),),
        tuple(EvalItem("vote", "tabular", last, rho, SOURCE_WORLD, rho is None)
              for rho in TARGET_NOISE), curves=False)


# --- claims ----------------------------------------------------------------------------------


def _worst(results: list[EvalResult], world: str, rho: int | None) -> tuple[Stat, str]:
    """The worst checkpoint's Eq. (5) collision rate in ``world``, and the cell that shows it
    with all checkpoints' mean and max and the collisions per 100 m at that checkpoint."""
    worst = worst_checkpoint(in_worlds(results, (world,)), rho)
    return worst.rate, worst.text()


def fig8_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    results = eval_results(plan, scale, seeds, out)
    office_like = in_worlds(results, OFFICE_LIKE)
    rows = []
    for world in OFFICE_LIKE:
        for rho, limit in LIMITS.items():
            rate, text = _worst(results, world, rho)
            rows.append(Claim("fig8", f"Eq. (5) wander collisions in {world}, target "
                              f"{noise(rho)}, worst checkpoint (mean over seeds)",
                              "collision-free" if rho is None else "collisions rarely occur",
                              text, f"<= {limit:.0%}", status(rate.mean <= limit, rate)))
    rows.append(Claim("fig8", f"Eq. (5) wander collisions in {STRESS_WORLD}, worst checkpoint "
                      "(mean over seeds), by target noise", STRESS,
                      "; ".join(f"{noise(rho)}: {_worst(results, STRESS_WORLD, rho)[1]}"
                                for rho in TARGET_NOISE), "-", "info"))
    rows += [_outliers(office_like, method, ", ".join(OFFICE_LIKE)) for method in METHODS]
    rows.append(_outliers_info(in_worlds(results, (STRESS_WORLD,))))
    rows.append(_conf_claim(office_like))
    adhoc = by_checkpoint(office_like, "adhoc", None, "collision_rate")
    if adhoc:
        first, last = (Stat.of(adhoc[c]) for c in (min(adhoc), max(adhoc)))
        rows.append(Claim("fig8", "ad-hoc GRLPR worse after longer training (collisions in the "
                          "office-like targets, perfect target, first vs last checkpoint)",
                          "tendency to get worse", f"{first.pct()} -> {last.pct()}",
                          "last > first", status(last.mean > first.mean, first, last)))
    return rows


def _outlier_count(results: list[EvalResult], method: str) -> tuple[int, int]:
    rates = [float(r["collision_rate"]) for item, r in results if item.method == method]
    return sum(rate > OUTLIER_RATE for rate in rates), len(rates)


def _outliers(results: list[EvalResult], method: str, where: str) -> Claim:
    bad, total = _outlier_count(results, method)
    expect_none = method == "vote"
    return Claim("fig8", f"{METHODS[method]}: outlier policies (collisions in more than "
                 f"{OUTLIER_RATE:.0%} of the runs) over checkpoints, seeds, target noise and "
                 f"the office-like targets ({where})", "none" if expect_none else "some",
                 f"{bad} of {total}", "0" if expect_none else "> 0",
                 status((bad == 0) if expect_none else (bad > 0),
                        Stat.of([float(bad)]) if total else Stat.of([])))


def _outliers_info(results: list[EvalResult]) -> Claim:
    counts = {method: _outlier_count(results, method) for method in METHODS}
    return Claim("fig8", f"outlier policies in {STRESS_WORLD} over checkpoints, seeds and target "
                 "noise", STRESS, "; ".join(f"{METHODS[m]} {bad} of {total}"
                                           for m, (bad, total) in counts.items()), "-", "info")


@dataclass(frozen=True)
class ConfTrend:
    """Conf(pi') of the Eq. (5) policies beside their collisions. Conf is a number of the
    source checkpoint (one per seed and checkpoint, the same in every world and at every
    target noise), so the claim's correlation compares the sources' checkpoints."""

    by_checkpoint: dict[int, tuple[float, float]]  # episodes -> (mean Conf, mean collisions)
    pooled: float | None  # over every evaluation (the claim's number)
    within: float | None  # within each (checkpoint, world, target noise): seeds compared


def conf_trend(results: list[EvalResult]) -> ConfTrend:
    """:class:`ConfTrend` of the Eq. (5) evaluations among ``results``."""
    rows = [(item, int(r["checkpoint"]), float(r["conf"]), float(r["collision_rate"]))
            for item, r in results if item.method == "vote" and r.get("conf") is not None]
    marks = sorted({mark for _, mark, _, _ in rows})
    means = {mark: (float(np.mean([c for _, m, c, _ in rows if m == mark])),
                    float(np.mean([y for _, m, _, y in rows if m == mark]))) for mark in marks}
    return ConfTrend(means, correlation([(c, y) for _, _, c, y in rows]), correlation_within(
        [((mark, item.world, item.rho), c, y) for item, mark, c, y in rows]))


def _conf_claim(results: list[EvalResult]) -> Claim:
    corr = conf_trend(results).pooled
    return Claim("fig8", "Eq. (5): higher Conf(pi') performs better (correlation of Conf with "
                 "the collision rate over checkpoints, seeds, target noise and the office-like "
                 "targets)", "higher confidence, better",
                 "n/a" if corr is None else f"{corr:+.2f}", "< 0",
                 status(None if corr is None else corr < 0))


def escape_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    """fig8's Eq. (5) rows for a source with escape actions: information, since the paper
    suggests the remedy but reports no numbers for it."""
    results = eval_results(plan, scale, seeds, out)
    return [Claim("fig8-escape", f"Eq. (5) wander collisions in {world}, source trained with "
                  "escape actions, worst checkpoint (mean over seeds), by target noise",
                  "(not stated; Section 5.3 suggests the remedy)",
                  "; ".join(f"{noise(rho)}: {_worst(results, world, rho)[1]}"
                            for rho in TARGET_NOISE), "-", "info") for world in TARGETS]


def office_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    results = eval_results(plan, scale, seeds, out)
    rows = []
    for rho in TARGET_NOISE:
        found = [r for item, r in results if item.method == "vote" and item.rho == rho]
        rate = Stat.of([float(r["collision_rate"]) for r in found])
        per_100m = Stat.of([float(r["collisions_per_100m"]) for r in found])
        what = ("Eq. (5) wander collisions in office, the source's own training world, target "
                f"{noise(rho)}, last checkpoint")
        ours = f"{rate.pct()}; {per_100m.num(2)} per 100 m"
        if rho is None:  # "without noise, the agent navigates collision-free"
            rows.append(Claim("eq5-office", what, "the agent navigates collision-free", ours,
                              f"<= {LIMITS[None]:.0%}", status(rate.mean <= LIMITS[None], rate)))
        else:
            rows.append(Claim("eq5-office", what, "(not stated)", ours, "-", "info"))
    return rows


# --- figure ----------------------------------------------------------------------------------


def plot_fig8(results: list[EvalResult], folder: Path) -> list[Path]:
    """Collision rate by checkpoint: one row of panels per target world, one column per
    target noise, one line per method (mean over seeds, band min-max)."""
    worlds = [w for w in TARGETS if any(item.world == w for item, _ in results)]
    figure, axes = pyplot().subplots(len(worlds), len(TARGET_NOISE), sharex=True, sharey=True,
                                     figsize=(3.2 * len(TARGET_NOISE), 2.5 * len(worlds)),
                                     squeeze=False)
    for row, world in zip(axes, worlds, strict=True):
        here = in_worlds(results, (world,))
        for ax, rho in zip(row, TARGET_NOISE, strict=True):
            _panel(ax, here, rho)
            ax.set_title(f"{world}, target: {noise(rho)}", fontsize=9)
        row[0].set_ylabel("wander collision rate")
    for ax in axes[-1]:
        ax.set_xlabel("checkpoint (training episodes)")
    axes[0][0].legend(fontsize=7)
    figure.suptitle("Fig. 8: policies from every checkpoint in unknown worlds; mean over "
                    "seeds, band: min-max", fontsize=10)
    figure.tight_layout()
    return save_both(figure, folder / "fig8-collisions")


def _panel(ax: Any, results: list[EvalResult], rho: int | None) -> None:
    for i, method in enumerate(METHODS):
        per = by_checkpoint(results, method, rho, "collision_rate")
        if not per:
            continue
        x = np.array(sorted(per))
        values = [per[c] for c in x]
        ax.plot(x, [np.mean(v) for v in values], "o-", color=f"C{i}", label=METHODS[method],
                ms=3)
        ax.fill_between(x, [min(v) for v in values], [max(v) for v in values], color=f"C{i}",
                        alpha=0.15, lw=0)
    ax.grid(alpha=0.3)


def _files(plan: Plan, scale: Scale, seeds: list[int], out: Path, folder: Path) -> list[Path]:
    return plot_fig8(eval_results(plan, scale, seeds, out), folder)


EXPERIMENTS = (Experiment("fig8", fig8_plan, fig8_claims, _files),
               Experiment("fig8-escape", escape_plan, escape_claims),
               Experiment("eq5-office", office_plan, office_claims))
