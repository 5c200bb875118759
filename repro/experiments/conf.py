"""Conf(pi') (Eq. 4) of the Eq. (5) transfer during tabular training, perfect lines vs
rho = 10 (Section 5.2: 0.434 and 0.232)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from repro.claims import Claim, status
from repro.data import RunData, Stat, last_conf, series_runs
from repro.experiments.figures import band, pyplot, save_both
from repro.plans import Experiment, Plan, Scale, Series, Setup

PAPER_CONF = {"perfect lines": 0.434, "rho = 10": 0.232}


def conf_plan(setup: Setup) -> Plan:
    return Plan("conf", "Conf(pi') of the Eq. (5) transfer during training (tabular)", (
        Series("perfect lines", setup.tabular()), Series("rho = 10", setup.tabular(rho=10))),
        curves=False)


def conf_at(runs: list[RunData], episode: int) -> Stat:
    values = [row["conf_vote"] for r in runs for row in r.conf if row["episode"] == episode]
    return Stat.of(values)


def conf_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    perfect, noisy = (series_runs(plan, s.label, seeds, out) for s in plan.series)
    ends = {"perfect lines": last_conf(perfect), "rho = 10": last_conf(noisy)}
    rows = [Claim("conf", f"Conf(pi') of Eq. (5) at the end of training, {label}",
                  f"{PAPER_CONF[label]:.3f}", stat.num(), "within 0.05",
                  status(abs(stat.mean - PAPER_CONF[label]) <= 0.05, stat))
            for label, stat in ends.items()]
    rows.append(Claim("conf", "Conf(pi') lower with line noise", "0.434 > 0.232",
                      f"{ends['perfect lines'].num()} vs {ends['rho = 10'].num()}",
                      "perfect > rho = 10",
                      status(ends["perfect lines"].mean > ends["rho = 10"].mean,
                             *ends.values())))
    for label, found in (("perfect lines", perfect), ("rho = 10", noisy)):
        first = conf_at(found, scale.episodes // scale.checkpoints)
        rows.append(Claim("conf", f"Conf(pi') increases over training, {label}",
                          "increases asymptotically", f"{first.num()} at "
                          f"{scale.episodes // scale.checkpoints:,} episodes, "
                          f"{ends[label].num()} at the end", "end > first checkpoint",
                          status(ends[label].mean > first.mean, first, ends[label])))
    return rows


def plot_conf(plan: Plan, seeds: list[int], out: Path, folder: Path) -> list[Path]:
    figure, ax = pyplot().subplots(figsize=(6.5, 4))
    for i, series in enumerate(plan.series):
        runs = [r for r in series_runs(plan, series.label, seeds, out) if r.conf]
        if not runs:
            continue
        x = np.array([row["episode"] for row in runs[0].conf])
        rows = [np.array([row["conf_vote"] for row in r.conf]) for r in runs]
        band(ax, x, rows, f"{series.label} (ours)", f"C{i}")
        if series.label in PAPER_CONF:
            ax.axhline(PAPER_CONF[series.label], color=f"C{i}", ls="--", lw=1,
                       label=f"{series.label} (paper, converged)")
    ax.set_xlabel("training episodes")
    ax.set_ylabel("Conf(pi') of the Eq. (5) transfer")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{plan.title}\nmean over {len(seeds)} seed(s), band: min-max", fontsize=10)
    figure.tight_layout()
    return save_both(figure, folder / "conf")


def _files(plan: Plan, scale: Scale, seeds: list[int], out: Path, folder: Path) -> list[Path]:
    return plot_conf(plan, seeds, out, folder)


EXPERIMENTS = (Experiment("conf", conf_plan, conf_claims, _files),)
