"""The measurements behind REPORT.md's causes, made when the report is made, under the report's
first reading: how often line noise changes psi_r and how many of the set tau' bits holes turn
off (``repro/diagnostics.py``, eq5-cause's Monte Carlo), how many
observations in each target world have a psi_r for which fig8's transferred source has no
data, and the numbers of the finished experiments the causes compare (table growth, collisions
in the training world, with escape actions and with tau' by wall identity, psi_r alone in
fig6-cause, Conf by checkpoint in fig8, how the learning curves end, ...). Every field is None
or empty when the experiment it comes from is not in the folder."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from repro.claims import by_checkpoint, in_worlds
from repro.data import Stat, curve_end, eval_results, final, is_complete, series_runs
from repro.diagnostics import Reliability, TauPrimeLoss, psi_r_reliability, random_codes
from repro.experiment_worlds import OFFICE_LIKE, SOURCE_WORLD, TARGETS
from repro.experiments import eq5_cause, fig6_cause
from repro.experiments.fig8 import ConfTrend, conf_trend
from repro.plans import FULL, Plan, Scale, series_key
from repro.registry import plans
from repro.sweep import job_dir
from rlpr.readings import Reading, get_reading
from rlpr.regions import Variant, num_bits
from sim.config import SimConfig
from sim.loading import load_world

SAMPLES = 2000  # random poses per diagnostic
NOISE = {"perfect lines": None, "rho = 1": 1, "rho = 10": 10, "rho = 20": 20}
END_SHARE = 0.25
"""[choice] How a learning curve ends: its test blocks over the last quarter of training
against the quarter before (fig5 at full scale: episodes 30,000-35,000 vs 35,000-40,000)."""
FLIPS = (("rho = 1", 1, 0.0), ("rho = 10", 10, 0.0), ("rho = 20", 20, 0.0),
         ("rho = 20 + 5 cm", 20, 0.05), ("rho = 20 + 10 cm", 20, 0.10))


@dataclass(frozen=True)
class Diagnostics:
    reading_name: str
    reading: Reading
    reliability: dict[str, Reliability]  # in office: "rho = 10", "rho = 20 + 5 cm", ...
    # rho -> per world (office, the office-like targets): the set tau' bits holes turn off
    tau_prime_losses: dict[int, list[TauPrimeLoss]] = field(default_factory=dict)
    # eq5-cause: world ("" for all office-like targets) -> tau' mode -> collision rate
    by_wall: dict[str, dict[str, Stat]] = field(default_factory=dict)
    # world -> target noise -> share of random observations without data in the Eq. (5)
    # transfer of fig8's tabular source (the first seed's final policy)
    unseen: dict[str, dict[str, float]] = field(default_factory=dict)
    table_growth: float | None = None  # fig5: final table rows, rho = 20 over perfect lines
    in_source_world: float | None = None  # eq5-office: mean collision rate, perfect lines
    # world -> mean Eq. (5) collision rate over checkpoints and seeds, perfect lines
    with_escape: dict[str, float] = field(default_factory=dict)  # fig8-escape
    without_escape: dict[str, float] = field(default_factory=dict)  # fig8
    fig6_success: dict[str, Stat] = field(default_factory=dict)  # label -> final success
    fig6_collisions: dict[str, Stat] = field(default_factory=dict)
    # fig7, office-like targets: label -> (mean collision rate, mean steps per run)
    fig7_adhoc: dict[str, tuple[float, float]] = field(default_factory=dict)
    adhoc_first: float | None = None  # fig8: ad-hoc collisions at the first checkpoint
    conf_end: dict[str, Stat] = field(default_factory=dict)  # conf: label -> final Conf
    noisy_source_success: Stat | None = None  # conf's rho = 10 run: final test success
    noisy_source_rows: tuple[float, float] | None = None  # its table: first checkpoint, end
    # fig6-cause: label -> (final success, final timeouts); (the reading's, the what-if's limit)
    psi_r_alone: dict[str, tuple[Stat, Stat]] = field(default_factory=dict)
    step_limits: tuple[int, int] | None = None
    conf_trend: ConfTrend | None = None  # fig8: Conf(pi') and collisions by checkpoint
    # experiment -> series -> metric ("success", "collision") -> (the quarter before, the last)
    curve_ends: dict[str, dict[str, dict[str, tuple[Stat, Stat]]]] = field(default_factory=dict)
    scale: Scale = FULL  # the report's scale: its runs' length


def no_data_share(q_has_data: np.ndarray, world: str, sim: SimConfig, *, split: bool,
                  near_depth: float, samples: int = SAMPLES, seed: int = 0) -> float:
    """Share of random observations in ``world`` whose psi_r lacks data for some action."""
    complete: Any = np.asarray(q_has_data).all(axis=1)  # (num_codes,) bool
    _, codes, _ = random_codes(load_world(world), sim, seed, samples, split=split,
                               near_depth=near_depth)
    return float((~complete[codes]).sum()) / samples


def measure(out: Path, scale: Scale, seeds: list[int], reading: str) -> Diagnostics:
    """The diagnostics behind the causes, under the named reading's simulator, from what its
    jobs wrote in ``out``."""
    values = get_reading(reading)
    office = load_world(SOURCE_WORLD)
    reliability = {label: psi_r_reliability(office, values.sim(rho=rho, prolongation=prolong),
                                            near_depth=values.near_depth, samples=SAMPLES)
                   for label, rho, prolong in FLIPS}
    every = {name: plan for name, plan in plans(scale, reading).items()
             if is_complete(plan, scale, seeds, out)}
    found: dict[str, Any] = {"tau_prime_losses": eq5_cause.losses(reading), "scale": scale,
                             "curve_ends": {name: _curve_ends(plan, seeds, out)
                                            for name, plan in every.items()}}
    if "fig8" in every and seeds:
        found["unseen"] = _unseen(_policy(out, every["fig8"], seeds[0]), values)
    for name, helper in (("fig5", _fig5), ("fig6", _fig6), ("fig6-cause", _psi_r_alone),
                         ("fig7", _fig7), ("fig8", _fig8), ("fig8-escape", _escape),
                         ("eq5-office", _office), ("eq5-cause", _cause), ("conf", _conf)):
        if name in every:
            found.update(helper(every[name], scale, seeds, out))
    return Diagnostics(reading, values, reliability, **found)


def _policy(out: Path, fig8: Plan, seed: int) -> Path:
    return job_dir(out, "train", series_key(fig8, fig8.get("tabular"), seed)) / "policy.npz"


def _unseen(source_policy: Path, reading: Reading) -> dict[str, dict[str, float]]:
    """Per world and target noise, the share of observations without data in Eq. (5)."""
    from rlpr.policy import load_policy
    from rlpr.transfer import vote_transfer

    policy = load_policy(source_policy)
    _, codes, _ = policy.rows()
    variant: Variant = "split" if policy.variant == "split" else "eq1"
    transferred = vote_transfer(codes, policy.effective_q(), 1 << num_bits(variant))
    return {world: {label: no_data_share(transferred.has_data, world, reading.sim(rho=rho),
                                         split=variant == "split",
                                         near_depth=reading.near_depth)
                    for label, rho in NOISE.items()}
            for world in (SOURCE_WORLD, *TARGETS)}


Numbers = dict[str, Any]


def _fig5(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> Numbers:
    rows = {label: final(series_runs(plan, label, seeds, out), "observations")
            for label in ("perfect lines", "rho = 20")}
    return {"table_growth": rows["rho = 20"].mean / rows["perfect lines"].mean}


def _fig6(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> Numbers:
    runs = {s.label: series_runs(plan, s.label, seeds, out) for s in plan.series}
    return {"fig6_success": {k: final(v, "final_success_rate") for k, v in runs.items()},
            "fig6_collisions": {k: final(v, "final_collision_rate") for k, v in runs.items()}}


def _curve_ends(plan: Plan, seeds: list[int], out: Path
                ) -> dict[str, dict[str, tuple[Stat, Stat]]]:
    runs = {s.label: series_runs(plan, s.label, seeds, out) for s in plan.series}
    return {label: {key: curve_end(found, key, END_SHARE) for key in ("success", "collision")}
            for label, found in runs.items()}


def _psi_r_alone(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> Numbers:
    return {"psi_r_alone": fig6_cause.outcomes(plan, seeds, out),
            "step_limits": fig6_cause.step_limits(plan)}


def _fig7(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> Numbers:
    results = in_worlds(eval_results(plan, scale, seeds, out), OFFICE_LIKE)
    return {"fig7_adhoc": {s.label: (
        float(np.mean([r["collision_rate"] for item, r in results if item.series == s.label])),
        float(np.mean([r["mean_steps"] for item, r in results if item.series == s.label])))
        for s in plan.series}}


def _perfect_means(results: list[Any], worlds: tuple[str, ...]) -> dict[str, float]:
    """Per world, the mean Eq. (5) collision rate with perfect lines over checkpoints, seeds."""
    return {world: float(np.mean([r["collision_rate"] for item, r in results
                                  if item.world == world and item.rho is None
                                  and item.method == "vote"]))
            for world in worlds if any(item.world == world for item, _ in results)}


def _fig8(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> Numbers:
    results = eval_results(plan, scale, seeds, out)
    adhoc = by_checkpoint(in_worlds(results, OFFICE_LIKE), "adhoc", None, "collision_rate")
    return {"without_escape": _perfect_means(results, TARGETS),
            "adhoc_first": float(np.mean(adhoc[min(adhoc)])) if adhoc else None,
            "conf_trend": conf_trend(in_worlds(results, OFFICE_LIKE))}


def _escape(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> Numbers:
    return {"with_escape": _perfect_means(eval_results(plan, scale, seeds, out), TARGETS)}


def _office(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> Numbers:
    means = _perfect_means(eval_results(plan, scale, seeds, out), (SOURCE_WORLD,))
    return {"in_source_world": means.get(SOURCE_WORLD)}


def _cause(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> Numbers:
    results = eval_results(plan, scale, seeds, out)
    return {"by_wall": {world or "": dict(eq5_cause.rates(results, world))
                        for world in (*OFFICE_LIKE, None)}}


def _conf(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> Numbers:
    runs = {s.label: series_runs(plan, s.label, seeds, out) for s in plan.series}
    noisy = [r for r in runs["rho = 10"] if r.conf]
    ends = {k: Stat.of([float(r.conf[-1]["conf_vote"]) for r in v if r.conf])
            for k, v in runs.items()}
    first_mark = scale.episodes // scale.checkpoints
    first = [row["observations"] for r in noisy for row in r.conf if row["episode"] == first_mark]
    rows = (float(np.mean(first)), float(np.mean([r.conf[-1]["observations"] for r in noisy])))
    return {"conf_end": ends, "noisy_source_success": final(runs["rho = 10"],
                                                            "final_success_rate"),
            "noisy_source_rows": rows if first else None}
