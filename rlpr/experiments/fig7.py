"""Fig. 7: GRLPR policies (split regions, Section 5) trained with perfect lines and at
rho = 10, run as they are (ad-hoc transfer) in the unknown world, wander mode."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rlpr.experiments.claims import Claim, status
from rlpr.experiments.data import Stat, eval_results
from rlpr.experiments.figures import pyplot, save_both
from rlpr.experiments.plans import STRESS_WORLD, EvalItem, Experiment, Plan, Scale, Series, Setup

METRICS = ("mean_clearance", "middle_band_share", "collision_rate")


def fig7_plan(setup: Setup) -> Plan:
    return Plan("fig7", "Fig. 7: ad-hoc transfer of GRLPR policies to floor", (
        Series("perfect lines", setup.run(variant="split")),
        Series("rho = 10", setup.run(variant="split", rho=10))),
        (EvalItem("adhoc", "perfect lines", -1, None, STRESS_WORLD, True),
         EvalItem("adhoc", "rho = 10", -1, None, STRESS_WORLD, True)))


def fig7_metrics(plan: Plan, scale: Scale, seeds: list[int], out: Path
                 ) -> dict[str, dict[str, Stat]]:
    """Per series, the mean over seeds of each metric of its evaluations."""
    results = eval_results(plan, scale, seeds, out)
    return {s.label: {name: Stat.of([float(r[name]) for item, r in results
                                     if item.series == s.label])
                      for name in METRICS}
            for s in plan.series}


def fig7_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    m = fig7_metrics(plan, scale, seeds, out)
    clean, noisy = m["perfect lines"], m["rho = 10"]
    return [
        Claim("fig7", "rho = 10-trained keeps more clearance than clean-trained (floor, "
              "wander, mean clearance)", "clean drives much closer to walls",
              f"rho = 10: {noisy['mean_clearance'].num(2)} m; perfect: "
              f"{clean['mean_clearance'].num(2)} m", "rho = 10 > perfect",
              status(noisy["mean_clearance"].mean > clean["mean_clearance"].mean,
                     noisy["mean_clearance"], clean["mean_clearance"])),
        Claim("fig7", "rho = 10-trained keeps to the middle of corridors (share of corridor "
              "steps in the middle band)", "predominantly in the middle",
              f"rho = 10: {noisy['middle_band_share'].pct()}; perfect: "
              f"{clean['middle_band_share'].pct()}", "rho = 10 > perfect",
              status(noisy["middle_band_share"].mean > clean["middle_band_share"].mean,
                     noisy["middle_band_share"], clean["middle_band_share"])),
        Claim("fig7", "wander collision rate of the ad-hoc policies", "(not stated)",
              f"rho = 10: {noisy['collision_rate'].pct()}; perfect: "
              f"{clean['collision_rate'].pct()}", "-", "info"),
    ]


def plot_fig7(metrics: dict[str, dict[str, Stat]], folder: Path) -> list[Path]:
    figure, axes = pyplot().subplots(1, 3, figsize=(10, 3.4))
    labels = list(metrics)
    for ax, name in zip(axes, METRICS, strict=True):
        stats = [metrics[label][name] for label in labels]
        means = np.array([s.mean for s in stats])
        errors = np.array([[s.mean - s.low for s in stats], [s.high - s.mean for s in stats]])
        ax.bar(labels, means, yerr=errors, color=[f"C{i}" for i in range(len(labels))],
               capsize=4)
        ax.set_title(name.replace("_", " "), fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    figure.suptitle("Fig. 7: ad-hoc GRLPR transfer to floor (wander) by training noise; "
                    "mean over seeds, bars: min-max", fontsize=10)
    figure.tight_layout()
    return save_both(figure, folder / "fig7-metrics")


def _files(plan: Plan, scale: Scale, seeds: list[int], out: Path, folder: Path) -> list[Path]:
    return plot_fig7(fig7_metrics(plan, scale, seeds, out), folder)


EXPERIMENTS = (Experiment("fig7", fig7_plan, fig7_claims, _files),)
