"""Measurements that explain results: how much line noise changes what the robot perceives.

``psi_r_reliability`` places a noise-free and a noisy sensor at the same random poses and
counts how often the noisy psi_r equals the noise-free one, and how often each bit flips.
This is the quantity the learner suffers from: every flip is a different observation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rlpr.kernels import rlpr_code
from rlpr.regions import DEFAULT_NEAR_DEPTH, Variant, bit_labels
from sim.config import SimConfig
from sim.simulator import Simulator
from sim.world import World


@dataclass(frozen=True)
class Reliability:
    rho: int | None
    prolongation: float
    samples: int
    same_psi_r: float  # share of observations whose psi_r equals the noise-free psi_r
    bit_flip: dict[str, float]  # per bit label, the share of observations where it differs
    pieces_per_observation: float  # detected segments, on average


def psi_r_reliability(world: World, noisy: SimConfig, *, variant: Variant = "eq1",
                      near_depth: float = DEFAULT_NEAR_DEPTH, samples: int = 3000,
                      seed: int = 0) -> Reliability:
    """Compare psi_r under ``noisy`` with the noise-free psi_r at ``samples`` random poses."""
    clean = Simulator(world, noisy.model_copy(update={"rho": None, "prolongation": 0.0}), seed)
    noisy_sim = Simulator(world, noisy, seed + 1)
    labels = bit_labels(variant)
    flips = np.zeros(len(labels))
    same = 0
    pieces = 0
    split = variant == "split"
    radius = noisy.robot_radius
    for _ in range(samples):
        clean.reset()
        noisy_sim.reset((float(clean.pose[0]), float(clean.pose[1]), float(clean.pose[2])))
        a = int(rlpr_code(clean.buffers.lines, clean.num_lines, split, radius, near_depth))
        b = int(rlpr_code(noisy_sim.buffers.lines, noisy_sim.num_lines, split, radius,
                          near_depth))
        same += a == b
        pieces += noisy_sim.num_lines
        diff = a ^ b
        for k in range(len(labels)):
            flips[k] += (diff >> k) & 1
    return Reliability(
        rho=noisy.rho, prolongation=noisy.prolongation, samples=samples,
        same_psi_r=same / samples,
        bit_flip={label: float(f / samples) for label, f in zip(labels, flips, strict=True)},
        pieces_per_observation=pieces / samples,
    )
