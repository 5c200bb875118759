"""The measurements behind REPORT.md's causes, made when the report is made: how often line
noise changes psi_r (``rlpr/diagnostics.py``), and how many observations in the target world
have a psi_r for which the transferred policy has no data."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rlpr.diagnostics import Reliability, psi_r_reliability
from rlpr.experiments.data import eval_results, is_complete
from rlpr.experiments.plans import Scale, series_key
from rlpr.experiments.registry import plans
from rlpr.experiments.sweep import job_dir
from rlpr.experiments.worlds import SOURCE_WORLD
from rlpr.kernels import rlpr_code
from rlpr.readings import Reading, get_reading
from rlpr.regions import Variant, num_bits
from sim.config import SimConfig
from sim.loading import load_world
from sim.simulator import Simulator

SAMPLES = 2000  # random poses per diagnostic


@dataclass(frozen=True)
class Diagnostics:
    reliability: dict[str, Reliability]  # "rho = 10", "rho = 20 + 5 cm", ...
    unseen: dict[str, float]  # target noise -> share of floor observations lacking data
    # eq5-office: mean collision rate of the Eq. (5) policies wandering in office (perfect
    # lines), when that experiment is in the folder
    in_source_world: float | None = None
    # fig8-escape: mean collision rate in floor over checkpoints and seeds, perfect lines, of
    # Eq. (5) policies whose source had escape actions, when that experiment is in the folder
    with_escape: float | None = None


def no_data_share(q_has_data: np.ndarray, world: str, sim: SimConfig, *, split: bool,
                  near_depth: float, samples: int = SAMPLES, seed: int = 0) -> float:
    """Share of random observations in ``world`` whose psi_r lacks data for some action."""
    complete: Any = np.asarray(q_has_data).all(axis=1)  # (num_codes,) bool
    simulator = Simulator(load_world(world), sim, seed)
    missing = 0
    for _ in range(samples):
        simulator.reset()
        code = rlpr_code(simulator.buffers.lines, simulator.num_lines, split,
                         sim.robot_radius, near_depth)
        missing += not complete[code]
    return missing / samples


def measure(out: Path, scale: Scale, seeds: list[int], reading: str) -> Diagnostics:
    """The diagnostics behind the causes, under the named reading's simulator, from what its
    jobs wrote in ``out`` (fig8's tabular source of the first seed, eq5-office, fig8-escape)."""
    values = get_reading(reading)
    office = load_world(SOURCE_WORLD)
    reliability = {
        label: psi_r_reliability(office, values.sim(rho=rho, prolongation=prolong),
                                 near_depth=values.near_depth, samples=SAMPLES)
        for label, rho, prolong in (("rho = 1", 1, 0.0), ("rho = 10", 10, 0.0),
                                    ("rho = 20", 20, 0.0), ("rho = 20 + 5 cm", 20, 0.05))
    }
    every = plans(scale, reading)
    fig8 = every["fig8"]
    unseen: dict[str, float] = {}
    if seeds:
        source = job_dir(out, "train", series_key(fig8, fig8.get("tabular"), seeds[0]))
        unseen = _unseen(source / "policy.npz", values)

    def perfect_lines_collisions(name: str) -> float | None:
        """Mean wander collision rate with perfect lines of experiment ``name``, if done."""
        if not is_complete(every[name], scale, seeds, out):
            return None
        return float(np.mean([float(r["collision_rate"])
                              for item, r in eval_results(every[name], scale, seeds, out)
                              if item.rho is None]))

    return Diagnostics(reliability, unseen, perfect_lines_collisions("eq5-office"),
                       perfect_lines_collisions("fig8-escape"))


def _unseen(source_policy: Path, reading: Reading) -> dict[str, float]:
    """Share of observations in floor without data in the Eq. (5) transfer of the source."""
    if not source_policy.is_file():
        return {}
    from rlpr.policy import load_policy
    from rlpr.transfer import vote_transfer

    policy = load_policy(source_policy)
    _, codes, _ = policy.rows()
    variant: Variant = "split" if policy.variant == "split" else "eq1"
    transferred = vote_transfer(codes, policy.effective_q(), 1 << num_bits(variant))
    return {label: no_data_share(transferred.has_data, "floor", reading.sim(rho=rho),
                                 split=variant == "split", near_depth=reading.near_depth)
            for label, rho in (("perfect lines", None), ("rho = 10", 10), ("rho = 20", 20))}
