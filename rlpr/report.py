"""Figures, per-experiment CSV tables and ``REPORT.md`` from the finished jobs of a sweep.

Everything here reads what the jobs wrote (``done.json``, ``curves.csv``, ``conf.csv``,
``result.json``); nothing is hard-coded but the paper's claims (:func:`claims`). Over seeds
every figure shows the mean and, as a band, the **min-max range**; learning curves are first
smoothed per seed by a moving mean over 10 test blocks (1,000 episodes at full scale).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rlpr import findings
from rlpr.experiments import (
    INITIALISED,
    SCRATCH,
    SMOOTH_BLOCKS,
    Plan,
    RunData,
    Scale,
    Stat,
    copy_trajectories,
    eval_results,
    final,
    is_complete,
    last_conf,
    mean_over_training,
    plans,
    series_key,
    series_runs,
    smooth,
    write_evals_csv,
    write_runs_csv,
)
from rlpr.sweep import METHODS, SweepResult, job_dir
from sim.atomic import atomic_write_bytes

# --- figures -----------------------------------------------------------------------------------


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_both(figure: Any, stem: Path) -> list[Path]:
    """Write ``stem``.png and ``stem``.svg atomically; returns the paths."""
    paths = []
    for suffix in (".png", ".svg"):
        buffer = io.BytesIO()
        metadata = {"Software": None} if suffix == ".png" else {"Date": None}
        figure.savefig(buffer, format=suffix[1:], dpi=110, metadata=metadata)
        path = stem.with_suffix(suffix)
        atomic_write_bytes(path, buffer.getvalue())
        paths.append(path)
    _pyplot().close(figure)
    return paths


def _band(ax: Any, x: np.ndarray, rows: list[np.ndarray], label: str, colour: str) -> None:
    size = min(r.size for r in rows)
    data = np.stack([r[:size] for r in rows])
    ax.plot(x[:size], data.mean(axis=0), color=colour, lw=1.6, label=label)
    if data.shape[0] > 1:
        ax.fill_between(x[:size], data.min(axis=0), data.max(axis=0), color=colour, alpha=0.2,
                        lw=0)


def plot_learning(plan: Plan, seeds: list[int], out: Path, folder: Path) -> list[Path]:
    plt = _pyplot()
    figure, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharex=True)
    for i, series in enumerate(plan.series):
        runs = series_runs(plan, series.label, seeds, out)
        if not runs:
            continue
        colour = f"C{i}"
        _band(axes[0], runs[0].episodes, [smooth(r.success) for r in runs], series.label, colour)
        _band(axes[1], runs[0].episodes, [smooth(r.collision) for r in runs], series.label,
              colour)
    for ax, name in zip(axes, ("test success", "test collisions"), strict=True):
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("training episodes")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="lower right")
    figure.suptitle(f"{plan.title}\nmean over {len(seeds)} seed(s), band: min-max over seeds, "
                    f"moving mean of {SMOOTH_BLOCKS} test blocks", fontsize=10)
    figure.tight_layout()
    return save_both(figure, folder / f"{plan.name}-curves")


def plot_transfer_init(plan: Plan, seeds: list[int], out: Path, folder: Path) -> list[Path]:
    """The two conditions in the target world overlaid: test success and collisions."""
    plt = _pyplot()
    figure, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharex=True)
    for i, label in enumerate((SCRATCH, INITIALISED)):
        runs = series_runs(plan, label, seeds, out)
        if not runs:
            continue
        for ax, rows in ((axes[0], [smooth(r.success) for r in runs]),
                         (axes[1], [smooth(r.collision) for r in runs])):
            _band(ax, runs[0].episodes, rows, label, f"C{i}")
    for ax, name in zip(axes, ("test success", "test collisions"), strict=True):
        ax.axvline(EARLY_EPISODES, color="0.5", ls=":", lw=1)
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("training episodes in floor")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].axhline(SUCCESS_LEVEL, color="0.5", ls="--", lw=0.8)
    axes[0].legend(fontsize=8, loc="lower right")
    figure.suptitle(f"{plan.title}\nmean over {len(seeds)} seed(s), band: min-max over seeds, "
                    f"moving mean of {SMOOTH_BLOCKS} test blocks; dotted: "
                    f"{EARLY_EPISODES:,} episodes", fontsize=10)
    figure.tight_layout()
    return save_both(figure, folder / f"{plan.name}-curves")


def plot_conf(plan: Plan, seeds: list[int], out: Path, folder: Path,
              paper: dict[str, float]) -> list[Path]:
    plt = _pyplot()
    figure, ax = plt.subplots(figsize=(6.5, 4))
    for i, series in enumerate(plan.series):
        runs = [r for r in series_runs(plan, series.label, seeds, out) if r.conf]
        if not runs:
            continue
        x = np.array([row["episode"] for row in runs[0].conf])
        rows = [np.array([row["conf_vote"] for row in r.conf]) for r in runs]
        _band(ax, x, rows, f"{series.label} (ours)", f"C{i}")
        if series.label in paper:
            ax.axhline(paper[series.label], color=f"C{i}", ls="--", lw=1,
                       label=f"{series.label} (paper, converged)")
    ax.set_xlabel("training episodes")
    ax.set_ylabel("Conf(pi') of the Eq. (5) transfer")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{plan.title}\nmean over {len(seeds)} seed(s), band: min-max", fontsize=10)
    figure.tight_layout()
    return save_both(figure, folder / "conf")


def plot_fig7(metrics: dict[str, dict[str, Stat]], folder: Path) -> list[Path]:
    plt = _pyplot()
    names = ("mean_clearance", "middle_band_share", "collision_rate")
    figure, axes = plt.subplots(1, 3, figsize=(10, 3.4))
    labels = list(metrics)
    for ax, name in zip(axes, names, strict=True):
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


def plot_fig8(results: list[tuple[Any, dict[str, Any]]], folder: Path) -> list[Path]:
    plt = _pyplot()
    targets = sorted({item.rho for item, _ in results}, key=lambda r: -1 if r is None else r)
    figure, axes = plt.subplots(1, len(targets), figsize=(3.4 * len(targets), 3.6), sharey=True,
                                squeeze=False)
    for ax, rho in zip(axes[0], targets, strict=True):
        for i, method in enumerate(METHODS):
            by_ckpt = _by_checkpoint(results, method, rho, "collision_rate")
            if not by_ckpt:
                continue
            x = np.array(sorted(by_ckpt))
            values = [by_ckpt[c] for c in x]
            mean = np.array([np.mean(v) for v in values])
            ax.plot(x, mean, "o-", color=f"C{i}", label=METHODS[method], ms=4)
            ax.fill_between(x, [min(v) for v in values], [max(v) for v in values],
                            color=f"C{i}", alpha=0.15, lw=0)
        ax.set_title("target: " + _noise(rho),
                     fontsize=9)
        ax.set_xlabel("checkpoint (training episodes)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("wander collision rate")
    axes[0][0].legend(fontsize=8)
    figure.suptitle("Fig. 8: policies from every checkpoint in floor; mean over seeds, "
                    "band: min-max", fontsize=10)
    figure.tight_layout()
    return save_both(figure, folder / "fig8-collisions")


def _by_checkpoint(results: list[tuple[Any, dict[str, Any]]], method: str, rho: int | None,
                   key: str) -> dict[int, list[float]]:
    found: dict[int, list[float]] = {}
    for item, result in results:
        if item.method == method and item.rho == rho:
            found.setdefault(int(result["checkpoint"]), []).append(float(result[key]))
    return found


# --- the paper's claims beside ours --------------------------------------------------------------


@dataclass(frozen=True)
class Claim:
    """One row of the table: a claim of the paper, our measurement and the criterion."""

    experiment: str
    what: str
    paper: str
    ours: str
    criterion: str
    status: str  # "matches", "differs", "no data" or "info" (no criterion)


def _status(ok: bool | None, *stats: Stat) -> str:
    if any(s.count == 0 for s in stats) or ok is None:
        return "no data"
    return "matches" if ok else "differs"


def _monotone(values: list[float], tolerance: float = 0.02) -> bool:
    return all(b <= a + tolerance for a, b in itertools.pairwise(values))


def _fig5(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    runs = {s.label: series_runs(plan, s.label, seeds, out) for s in plan.series}
    rows = []
    for label, found in runs.items():
        st = final(found, "final_success_rate")
        rows.append(Claim("fig5", f"test success after {scale.episodes:,} episodes, {label}",
                          "95 % (reached up to rho = 20)", st.pct(), "mean >= 95 %",
                          _status(st.mean >= 0.95, st)))
    collisions = {label: final(found, "final_collision_rate") for label, found in runs.items()}
    means = [s.mean for s in collisions.values()]
    rows.append(Claim("fig5", "final collisions differ little between noise levels",
                      "small differences", "; ".join(f"{k}: {s.pct()}" for k, s in
                                                     collisions.items()),
                      "max - min of the means <= 5 points",
                      _status(max(means) - min(means) <= 0.05, *collisions.values())))
    area = {label: mean_over_training(found) for label, found in runs.items()}
    rows.append(Claim("fig5", "learning is slower with more noise (mean test success over "
                      "training)", "slower as rho grows",
                      "; ".join(f"{k}: {s.pct()}" for k, s in area.items()),
                      "non-increasing in rho (2-point tolerance)",
                      _status(_monotone([s.mean for s in area.values()]), *area.values())))
    return rows


def _fig5_prolong(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    without, prolonged, low, closed = (
        mean_over_training(series_runs(plan, s.label, seeds, out)) for s in plan.series)
    final_prolonged = final(series_runs(plan, plan.series[1].label, seeds, out),
                            "final_success_rate")
    final_closed = final(series_runs(plan, plan.series[3].label, seeds, out),
                         "final_success_rate")
    return [
        Claim("fig5-prolong", "prolongation improves learning at rho = 20 (mean test success "
              "over training)", "significant improvement",
              f"with {prolonged.pct()}, without {without.pct()}", "with > without",
              _status(prolonged.mean > without.mean, prolonged, without)),
        Claim("fig5-prolong", "with prolongation rho = 20 is comparable to very low noise",
              "comparable to rho = 1", f"with {prolonged.pct()}, rho = 1 {low.pct()}",
              "means within 5 points", _status(abs(prolonged.mean - low.mean) <= 0.05,
                                               prolonged, low)),
        Claim("fig5-prolong", f"test success after {scale.episodes:,} episodes, rho = 20 with "
              "prolongation", "(not stated)", final_prolonged.pct(), "-", "info"),
        Claim("fig5-prolong", "with 10 cm prolongation (every 20 cm hole closes) rho = 20 is "
              "comparable to very low noise (mean test success over training)",
              "comparable to rho = 1", f"10 cm {closed.pct()}, rho = 1 {low.pct()}",
              "means within 5 points", _status(abs(closed.mean - low.mean) <= 0.05, closed, low)),
        Claim("fig5-prolong", f"test success after {scale.episodes:,} episodes, rho = 20 with "
              "10 cm prolongation", "95 % (reached up to rho = 20)", final_closed.pct(),
              "mean >= 95 %", _status(final_closed.mean >= 0.95, final_closed)),
    ]


def _fig6(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    runs = {s.label: series_runs(plan, s.label, seeds, out) for s in plan.series}
    success = {k: final(v, "final_success_rate") for k, v in runs.items()}
    collisions = {k: final(v, "final_collision_rate") for k, v in runs.items()}
    sixty = success["sigma = 60 %"]
    return [
        Claim("fig6", f"test success after {scale.episodes:,} episodes, sigma = 60 %",
              "about two thirds", sixty.pct(), "mean within 10 points of 66.7 %",
              _status(abs(sixty.mean - 2 / 3) <= 0.10, sixty)),
        Claim("fig6", "success falls as sigma falls", "lower for higher distortion",
              "; ".join(f"{k}: {s.pct()}" for k, s in success.items()),
              "non-increasing from 95 % to 20 % (2-point tolerance)",
              _status(_monotone([s.mean for s in success.values()]), *success.values())),
        Claim("fig6", "collisions negligible for every sigma", "more or less negligible",
              "; ".join(f"{k}: {s.pct()}" for k, s in collisions.items()),
              "every mean <= 5 %",
              _status(all(s.mean <= 0.05 for s in collisions.values()),
                      *collisions.values())),
    ]


def _conf(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    perfect, noisy = (series_runs(plan, s.label, seeds, out) for s in plan.series)
    ends = {"perfect lines": last_conf(perfect), "rho = 10": last_conf(noisy)}
    rows = [Claim("conf", f"Conf(pi') of Eq. (5) at the end of training, {label}",
                  f"{PAPER_CONF[label]:.3f}", stat.num(), "within 0.05",
                  _status(abs(stat.mean - PAPER_CONF[label]) <= 0.05, stat))
            for label, stat in ends.items()]
    rows.append(Claim("conf", "Conf(pi') lower with line noise", "0.434 > 0.232",
                      f"{ends['perfect lines'].num()} vs {ends['rho = 10'].num()}",
                      "perfect > rho = 10",
                      _status(ends["perfect lines"].mean > ends["rho = 10"].mean,
                              *ends.values())))
    for label, found in (("perfect lines", perfect), ("rho = 10", noisy)):
        first = _conf_at(found, scale.episodes // scale.checkpoints)
        rows.append(Claim("conf", f"Conf(pi') increases over training, {label}",
                          "increases asymptotically", f"{first.num()} at "
                          f"{scale.episodes // scale.checkpoints:,} episodes, "
                          f"{ends[label].num()} at the end", "end > first checkpoint",
                          _status(ends[label].mean > first.mean, first, ends[label])))
    return rows


PAPER_CONF = {"perfect lines": 0.434, "rho = 10": 0.232}


def _conf_at(runs: list[Any], episode: int) -> Stat:
    values = [row["conf_vote"] for r in runs for row in r.conf if row["episode"] == episode]
    return Stat.of(values)


def fig7_metrics(plan: Plan, scale: Scale, seeds: list[int], out: Path
                 ) -> dict[str, dict[str, Stat]]:
    results = eval_results(plan, scale, seeds, out)
    return {s.label: {name: Stat.of([float(r[name]) for item, r in results
                                     if item.series == s.label])
                      for name in ("mean_clearance", "middle_band_share", "collision_rate")}
            for s in plan.series}


def _fig7(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    m = fig7_metrics(plan, scale, seeds, out)
    clean, noisy = m["perfect lines"], m["rho = 10"]
    return [
        Claim("fig7", "rho = 10-trained keeps more clearance than clean-trained (floor, "
              "wander, mean clearance)", "clean drives much closer to walls",
              f"rho = 10: {noisy['mean_clearance'].num(2)} m; perfect: "
              f"{clean['mean_clearance'].num(2)} m", "rho = 10 > perfect",
              _status(noisy["mean_clearance"].mean > clean["mean_clearance"].mean,
                      noisy["mean_clearance"], clean["mean_clearance"])),
        Claim("fig7", "rho = 10-trained keeps to the middle of corridors (share of corridor "
              "steps in the middle band)", "predominantly in the middle",
              f"rho = 10: {noisy['middle_band_share'].pct()}; perfect: "
              f"{clean['middle_band_share'].pct()}", "rho = 10 > perfect",
              _status(noisy["middle_band_share"].mean > clean["middle_band_share"].mean,
                      noisy["middle_band_share"], clean["middle_band_share"])),
        Claim("fig7", "wander collision rate of the ad-hoc policies", "(not stated)",
              f"rho = 10: {noisy['collision_rate'].pct()}; perfect: "
              f"{clean['collision_rate'].pct()}", "-", "info"),
    ]


OUTLIER_RATE = 0.5  # [choice] a policy that collides in more than half its runs "fails"


def _fig8(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    results = eval_results(plan, scale, seeds, out)
    rows = []
    for rho, limit in ((None, 0.02), (1, 0.10), (10, 0.10), (20, 0.10)):
        worst, per = _worst_checkpoint(results, rho)
        rows.append(Claim("fig8", f"Eq. (5) wander collisions in floor, target {_noise(rho)}, "
                          "worst checkpoint (mean over seeds)",
                          "collision-free" if rho is None else "collisions rarely occur",
                          f"{worst.pct()} (all: {_pooled(per)})", f"<= {limit:.0%}",
                          _status(worst.mean <= limit, worst)))
    for method in METHODS:
        rates = [float(r["collision_rate"]) for item, r in results if item.method == method]
        bad = sum(rate > OUTLIER_RATE for rate in rates)
        expect_none = method == "vote"
        rows.append(Claim("fig8", f"{METHODS[method]}: outlier policies (collisions in more "
                          f"than {OUTLIER_RATE:.0%} of the runs) over checkpoints, seeds and "
                          "targets", "none" if expect_none else "some",
                          f"{bad} of {len(rates)}", "0" if expect_none else "> 0",
                          _status((bad == 0) if expect_none else (bad > 0),
                                  Stat.of([float(bad)]) if rates else Stat.of([]))))
    votes = [(float(r["conf"]), float(r["collision_rate"])) for item, r in results
             if item.method == "vote" and r.get("conf") is not None]
    corr = _correlation(votes)
    rows.append(Claim("fig8", "Eq. (5): higher Conf(pi') performs better (correlation of Conf "
                      "with the collision rate over checkpoints, seeds, targets)",
                      "higher confidence, better", "n/a" if corr is None else f"{corr:+.2f}",
                      "< 0", _status(None if corr is None else corr < 0)))
    adhoc = _by_checkpoint(results, "adhoc", None, "collision_rate")
    if adhoc:
        first, last = (Stat.of(adhoc[c]) for c in (min(adhoc), max(adhoc)))
        rows.append(Claim("fig8", "ad-hoc GRLPR worse after longer training (collisions, "
                          "perfect target, first vs last checkpoint)", "tendency to get worse",
                          f"{first.pct()} -> {last.pct()}", "last > first",
                          _status(last.mean > first.mean, first, last)))
    return rows


def _fig8_escape(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    """The issue's fig8 criteria applied to a source with escape actions: information, since
    the paper suggests the remedy but reports no numbers for it."""
    results = eval_results(plan, scale, seeds, out)
    rows = []
    for rho in (None, 1, 10, 20):
        worst, per = _worst_checkpoint(results, rho)
        rows.append(Claim("fig8-escape", "Eq. (5) wander collisions in floor, source trained "
                          f"with escape actions, target {_noise(rho)}, worst checkpoint (mean over "
                          "seeds)", "(not stated; Section 5.3 suggests the remedy)",
                          f"{worst.pct()} (all: {_pooled(per)})", "-", "info"))
    return rows


def _eq5_office(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    results = eval_results(plan, scale, seeds, out)
    rows = []
    for rho in (None, 1, 10, 20):
        rates = [float(r["collision_rate"]) for item, r in results
                 if item.method == "vote" and item.rho == rho]
        rows.append(Claim("eq5-office", "Eq. (5) wander collisions in office, the source's own "
                          f"training world, target {_noise(rho)}, last checkpoint", "(not stated)",
                          Stat.of(rates).pct(), "-", "info"))
    return rows


def _noise(rho: int | None) -> str:
    return "perfect lines" if rho is None else f"rho = {rho}"


def _worst_checkpoint(results: list[tuple[Any, dict[str, Any]]],
                      rho: int | None) -> tuple[Stat, dict[int, list[float]]]:
    """Eq. (5) collision rates by checkpoint at target ``rho``, and the worst checkpoint's mean
    over seeds."""
    per = _by_checkpoint(results, "vote", rho, "collision_rate")
    return Stat.of([max(float(np.mean(v)) for v in per.values())] if per else []), per


def _pooled(per: dict[int, list[float]]) -> str:
    values = [v for vs in per.values() for v in vs]
    return f"mean {np.mean(values):.1%}, max {max(values):.1%}" if values else "n/a"


def _correlation(pairs: list[tuple[float, float]]) -> float | None:
    if len(pairs) < 3:
        return None
    data = np.asarray(pairs)
    if data[:, 0].std() == 0 or data[:, 1].std() == 0:
        return None
    return float(np.corrcoef(data[:, 0], data[:, 1])[0, 1])


EARLY_EPISODES = 2_000  # [choice] "early on": the first 2,000 episodes in the target world
SUCCESS_LEVEL = 0.8  # [choice] episodes to 80 % success (10-block moving mean)
JUMP_BLOCKS = 5  # [choice] jump-start over the first 5 test blocks too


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


def _transfer_init(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    numbers = transfer_init_numbers(plan, seeds, out)
    scratch, init = numbers[SCRATCH], numbers[INITIALISED]
    early = min(EARLY_EPISODES, scale.transfer_episodes)
    rows = []
    for field, what in (("first_block", "the first test block (after 100 episodes)"),
                        ("first_blocks", f"the first {JUMP_BLOCKS} test blocks")):
        diff = _paired(numbers, field)
        rows.append(Claim("transfer-init", f"jump-start in floor: test success of {what}, "
                          "initialised minus from scratch", "(not stated)",
                          f"{diff.num()} (initialised {_mean_of(init, field).pct()}, from "
                          f"scratch {_mean_of(scratch, field).pct()})", "-", "info"))
    rows.append(Claim("transfer-init", f"episodes to {SUCCESS_LEVEL:.0%} test success in floor "
                      f"({SMOOTH_BLOCKS}-block moving mean)", "(not stated)",
                      f"initialised {_episodes_to_level(init)}; from scratch "
                      f"{_episodes_to_level(scratch)}", "-", "info"))
    gain, init_early, scratch_early = (_paired(numbers, "early_success"),
                                       _mean_of(init, "early_success"),
                                       _mean_of(scratch, "early_success"))
    rows.append(Claim("transfer-init", f"transfer-initialised learning beats learning from "
                      f"scratch early on (mean test success over the first {early:,} episodes "
                      "in floor)", "Q' gives \"a good general navigation behaviour from "
                      "scratch\" as a basis for new goal-directed tasks",
                      f"initialised {init_early.pct()}, from scratch {scratch_early.pct()} "
                      f"(difference {gain.num()})", "initialised > from scratch",
                      _status(init_early.mean > scratch_early.mean, init_early, scratch_early)))
    rows.append(Claim("transfer-init", f"test collisions over the first {early:,} episodes in "
                      "floor", "(not stated)",
                      f"initialised {_mean_of(init, 'early_collision').pct()}, from scratch "
                      f"{_mean_of(scratch, 'early_collision').pct()}", "-", "info"))
    return rows


def write_transfer_init_csv(plan: Plan, seeds: list[int], out: Path, folder: Path) -> Path:
    """One row per (condition, seed): the early-learning numbers and the run's key."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["condition", "seed", "key", "first_block_success",
                     f"first_{JUMP_BLOCKS}_blocks_success",
                     f"mean_success_first_{EARLY_EPISODES}_episodes",
                     f"mean_collision_first_{EARLY_EPISODES}_episodes",
                     f"episodes_to_{round(SUCCESS_LEVEL * 100)}pct", "final_success_rate",
                     "final_collision_rate", "init_from", "init_conf"])
    for label in (SCRATCH, INITIALISED):
        for r in series_runs(plan, label, seeds, out):
            if not r.success.size:
                continue
            n = learning_numbers(r)
            writer.writerow([label, r.seed, r.key, n.first_block, n.first_blocks,
                             n.early_success, n.early_collision,
                             "not reached" if n.to_level is None else n.to_level,
                             r.summary["final_success_rate"], r.summary["final_collision_rate"],
                             r.summary.get("init_from", ""), r.summary.get("init_conf", "")])
    path = folder / f"{plan.name}.csv"
    atomic_write_bytes(path, text.getvalue().encode())
    return path


CLAIMS = {"fig5": _fig5, "fig5-prolong": _fig5_prolong, "fig6": _fig6, "fig7": _fig7,
          "fig8": _fig8, "fig8-escape": _fig8_escape, "eq5-office": _eq5_office, "conf": _conf,
          "transfer-init": _transfer_init}


# --- REPORT.md -----------------------------------------------------------------------------------


def experiment_outputs(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Path]:
    """The figures and CSV tables of one finished experiment, in ``out/<name>/``."""
    folder = out / plan.name
    files = [write_runs_csv(plan, seeds, out, folder)]
    if plan.curves and plan.name != "conf":
        files += plot_learning(plan, seeds, out, folder)
    if plan.name == "conf":
        files += plot_conf(plan, seeds, out, folder, PAPER_CONF)
    if plan.name == "transfer-init":
        files.append(write_transfer_init_csv(plan, seeds, out, folder))
        files += plot_transfer_init(plan, seeds, out, folder)
    if plan.evals:
        results = eval_results(plan, scale, seeds, out)
        files.append(write_evals_csv(plan, results, folder))
        files += copy_trajectories(results, out, folder, plan.name)
        if plan.name == "fig7":
            files += plot_fig7(fig7_metrics(plan, scale, seeds, out), folder)
        if plan.name == "fig8":
            files += plot_fig8(results, folder)
    return files


def write_report(out: Path, scale: Scale, seeds: list[int], command: str,
                 sweep: SweepResult | None = None) -> Path:
    """Figures and tables of every experiment finished in ``out``, and ``out/REPORT.md``."""
    done = [p for p in plans(scale).values() if is_complete(p, scale, seeds, out)]
    sections, rows = [], []
    for plan in done:
        files = experiment_outputs(plan, scale, seeds, out)
        claims = CLAIMS[plan.name](plan, scale, seeds, out)
        rows += claims
        links = ", ".join(f"[{f.name}]({f.relative_to(out).as_posix()})" for f in files)
        pictures = [f for f in files if f.suffix == ".png"]
        sections.append(f"### {plan.name}: {plan.title}\n\n" + "".join(
            f"![{f.stem}]({f.relative_to(out).as_posix()})\n" for f in pictures)
            + f"\nFiles: {links}\n")
    text = _markdown(scale, seeds, command, rows, sections, done, sweep,
                     _diagnostics(scale, seeds, out, rows))
    path = out / "REPORT.md"
    atomic_write_bytes(path, text.encode())
    return path


def _diagnostics(scale: Scale, seeds: list[int], out: Path,
                 rows: list[Claim]) -> findings.Diagnostics | None:
    """The measurements behind the causes, when some claim differs."""
    if not any(c.status == "differs" for c in rows):
        return None
    fig8 = plans(scale)["fig8"]
    source = next((s for s in fig8.series if s.label == "tabular"), None)
    policy = None
    if source is not None and seeds:
        policy = job_dir(out, "train", series_key(fig8, source, seeds[0])) / "policy.npz"
    measured = findings.measure(policy)
    every = plans(scale)

    def perfect_lines_collisions(name: str) -> float | None:
        """Mean wander collision rate with perfect lines of experiment ``name``, if done."""
        if not is_complete(every[name], scale, seeds, out):
            return None
        return float(np.mean([float(r["collision_rate"])
                              for item, r in eval_results(every[name], scale, seeds, out)
                              if item.rho is None]))

    return dataclasses.replace(measured,
                               in_source_world=perfect_lines_collisions("eq5-office"),
                               with_escape=perfect_lines_collisions("fig8-escape"))


def _markdown(scale: Scale, seeds: list[int], command: str, rows: list[Claim],
              sections: list[str], done: list[Plan], sweep: SweepResult | None,
              diagnostics: findings.Diagnostics | None = None) -> str:
    missing = [name for name in CLAIMS if name not in {p.name for p in done}]
    head = [
        "# Reproducing Frommberger, \"Generalization and transfer learning in noise-affected "
        "robot navigation\"", "",
        f"Generated by `{command}`: **{scale.name}** scale, {len(seeds)} seed(s) "
        f"({', '.join(map(str, seeds))}), {scale.episodes:,} training episodes per run, "
        f"{scale.checkpoints} checkpoints, wander evaluations of {scale.eval_runs} runs x "
        f"{scale.eval_steps} steps in `floor` (eq5-office: in `office`); transfer-init: "
        f"{scale.transfer_episodes:,} "
        "goal-directed episodes in `floor`.", "",
        "Numbers are means over seeds, the min-max range over seeds in brackets. \"Final\" "
        "success and collision rates are the means of the last 10 test blocks (32 greedy test "
        "runs each). Figures: mean over seeds, band = min-max over seeds.", "",
    ]
    if scale.name != "full":
        head += ["**Quick scale: these numbers come from short runs and are not comparable "
                 "with the paper's; use them to check the pipeline, not the results.**", ""]
    if missing:
        head += [f"Not in this report (not finished in this folder at this scale and these "
                 f"seeds): {', '.join(missing)}.", ""]
    table = ["## Our numbers beside the paper's", "",
             "| experiment | claim | paper | ours | criterion | status |",
             "|---|---|---|---|---|---|"]
    table += [f"| {c.experiment} | {c.what} | {c.paper} | {c.ours} | {c.criterion} | "
              f"{c.status} |" for c in rows]
    diffs = [c for c in rows if c.status == "differs"]
    differences = ["", "## Differences and their causes", "",
                   "Every claim whose criterion our numbers miss, and why (rlpr/findings.py; "
                   "every number in a cause is measured when this report is made).", ""]
    causes: dict[str, str] = {}
    for c in diffs:
        name, text = (findings.cause(c.experiment, c.what, diagnostics) if diagnostics
                      else ("not measured", "The diagnostics did not run."))
        causes.setdefault(name, text)
        differences.append(f"- **{c.experiment}: {c.what}**: ours {c.ours}, paper {c.paper} "
                           f"(criterion: {c.criterion}). Cause: *{name}*.")
    if causes:
        differences += ["", "### The causes", ""]
        differences += [f"- *{name}*: {text}" for name, text in causes.items()]
    if not diffs:
        differences.append("- none: every measured claim meets its criterion.")
    return "\n".join(head + table + differences + ["", "## Experiments", ""] + sections
                     + _timing(sweep)) + "\n"


def _timing(sweep: SweepResult | None) -> list[str]:
    if sweep is None:
        return []
    trains = [r for r in sweep.results.values() if r.get("kind") == "train"]
    evals = [r for r in sweep.results.values() if r.get("kind") == "eval"]
    return ["", "## Time", "",
            f"This invocation: {len(sweep.ran)} job(s) run, {len(sweep.skipped)} reused from "
            f"the folder, {sweep.seconds:.1f} s wall time for the sweep.",
            f"Core-seconds in the jobs of this invocation's experiments ({len(trains)} "
            f"training and {len(evals)} evaluation jobs): training "
            f"{sum(float(r.get('seconds', 0)) for r in trains):.1f} s, evaluation "
            f"{sum(float(r.get('seconds', 0)) for r in evals):.1f} s."]
