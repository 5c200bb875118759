"""The measurements behind REPORT.md's causes, made when the report is made: how often line
noise changes psi_r (``rlpr/diagnostics.py``), and how many observations in the target world
have a psi_r for which the transferred policy has no data."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rlpr.diagnostics import Reliability, psi_r_reliability
from rlpr.kernels import rlpr_code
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
                  samples: int = SAMPLES, seed: int = 0) -> float:
    """Share of random observations in ``world`` whose psi_r lacks data for some action."""
    complete: Any = np.asarray(q_has_data).all(axis=1)  # (num_codes,) bool
    simulator = Simulator(load_world(world), sim, seed)
    missing = 0
    for _ in range(samples):
        simulator.reset()
        code = rlpr_code(simulator.buffers.lines, simulator.num_lines, split,
                         sim.robot_radius, 0.5)
        missing += not complete[code]
    return missing / samples


def measure(source_policy: Path | None) -> Diagnostics:
    """The diagnostics behind the causes; ``source_policy`` is fig8's tabular source (seed 0)."""
    office = load_world("office")
    reliability = {
        label: psi_r_reliability(office, SimConfig(rho=rho, prolongation=prolong),
                                 samples=SAMPLES)
        for label, rho, prolong in (("rho = 1", 1, 0.0), ("rho = 10", 10, 0.0),
                                    ("rho = 20", 20, 0.0), ("rho = 20 + 5 cm", 20, 0.05))
    }
    unseen: dict[str, float] = {}
    if source_policy is not None and source_policy.is_file():
        from rlpr.policy import load_policy
        from rlpr.transfer import vote_transfer

        policy = load_policy(source_policy)
        _, codes, _ = policy.rows()
        variant: Variant = "split" if policy.variant == "split" else "eq1"
        transferred = vote_transfer(codes, policy.effective_q(), 1 << num_bits(variant))
        for label, rho in (("perfect lines", None), ("rho = 10", 10), ("rho = 20", 20)):
            unseen[label] = no_data_share(transferred.has_data, "floor", SimConfig(rho=rho),
                                          split=variant == "split")
    return Diagnostics(reliability, unseen)
