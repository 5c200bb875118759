"""Fig. 7: GRLPR policies (split regions, Section 5) trained with perfect lines and at
rho = 10, run as they are (ad-hoc transfer) in unknown worlds, wander mode, perfect lines.

The claims (the rho = 10 policy keeps more clearance, keeps to the middle of corridors) are
judged over the office-like targets (per seed, the mean over them); ``floor``, the stress
world, is reported beside them. The trajectories shown are those in the first office-like
target.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from repro.claims import Claim, in_worlds, status
from repro.data import EvalResult, Stat, eval_results
from repro.experiment_worlds import OFFICE_LIKE, STRESS_WORLD, TARGETS
from repro.experiments.figures import pyplot, save_both
from repro.plans import EvalItem, Experiment, Plan, Scale, Series, Setup

METRICS = ("mean_clearance", "middle_band_share", "collision_rate")
LABELS = ("perfect lines", "rho = 10")
PICTURED = OFFICE_LIKE[0]


def fig7_plan(setup: Setup) -> Plan:
    return Plan("fig7", "Fig. 7: ad-hoc transfer of GRLPR policies to unknown worlds", (
        Series(LABELS[0], setup.run(variant="split")),
        Series(LABELS[1], setup.run(variant="split", rho=10))),
        tuple(EvalItem("adhoc", label, -1, None, world, world == PICTURED)
              for label in LABELS for world in TARGETS))


def fig7_metrics(results: list[EvalResult]) -> dict[str, dict[str, Stat]]:
    """Per series, each metric over seeds, where a seed's value is its mean over the worlds
    of ``results``."""
    found: dict[str, dict[str, Stat]] = {}
    for label in LABELS:
        mine = [(item, r) for item, r in results if item.series == label]
        seeds = sorted({int(r["seed"]) for _, r in mine})
        found[label] = {name: Stat.of([float(np.mean([r[name] for _, r in mine
                                                     if r["seed"] == seed]))
                                       for seed in seeds])
                        for name in METRICS}
    return found


def _compare(m: dict[str, dict[str, Stat]], metric: str, what: str, paper: str,
             unit: str = "") -> Claim:
    """The claim that the rho = 10-trained policy has more of ``metric`` than the clean one."""
    noisy, clean = m["rho = 10"][metric], m["perfect lines"][metric]
    show = (lambda s: f"{s.num(2)} m") if unit == "m" else (lambda s: s.pct())
    return Claim("fig7", what, paper, f"rho = 10: {show(noisy)}; perfect: {show(clean)}",
                 "rho = 10 > perfect", status(noisy.mean > clean.mean, noisy, clean))


def fig7_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    results = eval_results(plan, scale, seeds, out)
    m = fig7_metrics(in_worlds(results, OFFICE_LIKE))
    stress = fig7_metrics(in_worlds(results, (STRESS_WORLD,)))
    where = f"office-like targets {', '.join(OFFICE_LIKE)}"
    return [
        _compare(m, "mean_clearance", "rho = 10-trained keeps more clearance than clean-trained "
                 f"({where}, wander, mean clearance)", "clean drives much closer to walls",
                 unit="m"),
        _compare(m, "middle_band_share", "rho = 10-trained keeps to the middle of corridors "
                 f"({where}, share of corridor steps in the middle band)",
                 "predominantly in the middle"),
        Claim("fig7", f"wander collision rate of the ad-hoc policies ({where})", "(not stated)",
              f"rho = 10: {m['rho = 10']['collision_rate'].pct()}; perfect: "
              f"{m['perfect lines']['collision_rate'].pct()}", "-", "info"),
        Claim("fig7", f"clearance, middle band and collisions in {STRESS_WORLD} (stress world)",
              "(stress world: reported, not judged)", "; ".join(
                  f"{label}: {s['mean_clearance'].num(2)} m, {s['middle_band_share'].pct()}, "
                  f"{s['collision_rate'].pct()}" for label, s in stress.items()), "-", "info"),
    ]


def plot_fig7(results: list[EvalResult], folder: Path) -> list[Path]:
    """Each metric per target world and training noise (mean over seeds, bars min-max)."""
    worlds = [w for w in TARGETS if any(item.world == w for item, _ in results)]
    figure, axes = pyplot().subplots(1, len(METRICS), figsize=(12, 3.6))
    width = 0.8 / len(LABELS)
    for ax, name in zip(axes, METRICS, strict=True):
        for i, label in enumerate(LABELS):
            stats = [fig7_metrics(in_worlds(results, (w,)))[label][name] for w in worlds]
            errors = np.array([[s.mean - s.low for s in stats], [s.high - s.mean for s in stats]])
            ax.bar(np.arange(len(worlds)) + (i - 0.5) * width, [s.mean for s in stats], width,
                   yerr=errors, color=f"C{i}", capsize=3, label=f"trained with {label}")
        ax.set_xticks(np.arange(len(worlds)), worlds)
        ax.set_title(name.replace("_", " "), fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    figure.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=len(LABELS),
                  fontsize=8)
    figure.suptitle("Fig. 7: ad-hoc GRLPR transfer to unknown worlds (wander, perfect lines) "
                    "by training noise; mean over seeds, bars: min-max", fontsize=10)
    figure.tight_layout(rect=(0, 0.07, 1, 1))
    return save_both(figure, folder / "fig7-metrics")


def _files(plan: Plan, scale: Scale, seeds: list[int], out: Path, folder: Path) -> list[Path]:
    return plot_fig7(eval_results(plan, scale, seeds, out), folder)


EXPERIMENTS = (Experiment("fig7", fig7_plan, fig7_claims, _files),)
