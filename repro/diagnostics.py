"""Measurements that explain results: how much line noise changes what the robot perceives.

``psi_r_reliability`` places a noise-free and a noisy sensor at the same random poses and
counts how often the noisy psi_r equals the noise-free one, and how often each bit flips.
This is the quantity the learner suffers from: every flip is a different observation.

The poses and observations are made in one compiled loop (:func:`random_codes`,
:func:`codes_at`), with the same draws, in the same order, as :class:`~sim.simulator.Simulator`'s
``reset`` (a random start, the episode's holes, the observation) and so the same numbers as a
loop over it (``tests/repro/test_diagnostics.py`` checks both), 40x faster: the report measures
50,000 poses each time it is written.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from rlpr.kernels import rlpr_code
from rlpr.regions import DEFAULT_NEAR_DEPTH, Variant, bit_labels
from sim.arrays import WorldArrays, world_arrays
from sim.config import SimConfig, SimParams
from sim.kernels.robot import random_start
from sim.kernels.sensing import SensorBuffers, draw_episode_holes, make_buffers, observe
from sim.world import World


@dataclass(frozen=True)
class Reliability:
    rho: int | None
    prolongation: float
    samples: int
    same_psi_r: float  # share of observations whose psi_r equals the noise-free psi_r
    bit_flip: dict[str, float]  # per bit label, the share of observations where it differs
    pieces_per_observation: float  # detected segments, on average


@njit(cache=True)
def _codes(world: WorldArrays, params: SimParams, rng: np.random.Generator,
           buf: SensorBuffers, min_clearance: float, split: bool, radius: float,
           near_depth: float, poses: np.ndarray, draw_poses: bool, codes: np.ndarray,
           lines: np.ndarray) -> bool:
    """psi_r and the number of detected lines at each row of ``poses`` (drawn first if
    ``draw_poses``), as ``Simulator.reset`` observes; False if no start pose was found."""
    for i in range(poses.shape[0]):
        pose = poses[i]
        if draw_poses and not random_start(rng, world.walls, world.start_vertices,
                                           world.start_offsets, world.start_cdf,
                                           min_clearance, pose):
            return False
        draw_episode_holes(world.walls, params, rng, buf)
        n = observe(pose, world.walls, world.landmarks, params, rng, buf)
        codes[i] = rlpr_code(buf.lines, n, split, radius, near_depth)
        lines[i] = n
    return True


def _run_codes(world: World, config: SimConfig, seed: int, poses: np.ndarray | None,
               samples: int, split: bool, near_depth: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    arrays = world_arrays(world)
    params = config.kernel_params()
    draw = poses is None
    at = np.zeros((samples, 3)) if poses is None else np.array(poses, dtype=np.float64)
    codes, lines = np.zeros(samples, np.int64), np.zeros(samples, np.int64)
    if not _codes(arrays, params, np.random.default_rng(seed), make_buffers(arrays, params),
                  config.robot_radius + config.start_clearance, split, config.robot_radius,
                  near_depth, at, draw, codes, lines):
        raise RuntimeError(f"world {world.name!r}: no collision-free start found")
    return at, codes, lines


def random_codes(world: World, config: SimConfig, seed: int, samples: int, *, split: bool,
                 near_depth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``samples`` random start poses of ``world`` (a ``Simulator(world, config, seed)``'s
    resets), with psi_r and the detected lines at each: (poses, codes, lines)."""
    return _run_codes(world, config, seed, None, samples, split, near_depth)


def codes_at(world: World, config: SimConfig, seed: int, poses: np.ndarray, *, split: bool,
             near_depth: float) -> tuple[np.ndarray, np.ndarray]:
    """psi_r and the detected lines at the given poses, as ``Simulator(world, config, seed)``
    reset at each in turn observes them: (codes, lines)."""
    _, codes, lines = _run_codes(world, config, seed, poses, len(poses), split, near_depth)
    return codes, lines


def psi_r_reliability(world: World, noisy: SimConfig, *, variant: Variant = "eq1",
                      near_depth: float = DEFAULT_NEAR_DEPTH, samples: int = 3000,
                      seed: int = 0) -> Reliability:
    """Compare psi_r under ``noisy`` with the noise-free psi_r at ``samples`` random poses."""
    split = variant == "split"
    clean = noisy.model_copy(update={"rho": None, "prolongation": 0.0})
    poses, a, _ = random_codes(world, clean, seed, samples, split=split, near_depth=near_depth)
    b, pieces = codes_at(world, noisy, seed + 1, poses, split=split, near_depth=near_depth)
    labels = bit_labels(variant)
    diff = a ^ b
    flips = [int(((diff >> k) & 1).sum()) for k in range(len(labels))]
    same = int((a == b).sum())
    return Reliability(
        rho=noisy.rho, prolongation=noisy.prolongation, samples=samples,
        same_psi_r=same / samples,
        bit_flip={label: float(f / samples) for label, f in zip(labels, flips, strict=True)},
        pieces_per_observation=int(pieces.sum()) / samples,
    )
