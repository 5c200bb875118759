"""Measurements that explain results: how much line noise changes what the robot perceives.

``psi_r_reliability`` places a noise-free and a noisy sensor at the same random poses and
counts how often the noisy psi_r equals the noise-free one, and how often each bit flips.
This is the quantity the learner suffers from: every flip is a different observation.

``tau_prime_losses`` measures the mechanism behind the tau' flips: the share of set tau' bits
(set with perfect lines) that holes turn off, for tau' as the paper computes it (one piece
across the border, Eq. (1)) and for the what-if by wall identity (``rlpr.regions.TauPrime``),
beside :func:`hole_cover`, the share of wall the holes cover, which is what the first should
be if a bit turns off exactly when a hole covers its crossing point.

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

from rlpr.episodes import detected_line_ids
from rlpr.kernels import rlpr_code, rlpr_code_by_wall
from rlpr.regions import DEFAULT_NEAR_DEPTH, Variant, bit_labels, num_tau_prime_bits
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
           wall_codes: np.ndarray, lines: np.ndarray) -> bool:
    """psi_r (Eq. (1) and the what-if's by wall identity) and the number of detected lines at
    each row of ``poses`` (drawn first if ``draw_poses``), as ``Simulator.reset`` observes;
    False if no start pose was found."""
    for i in range(poses.shape[0]):
        pose = poses[i]
        if draw_poses and not random_start(rng, world.walls, world.start_vertices,
                                           world.start_offsets, world.start_cdf,
                                           min_clearance, pose):
            return False
        draw_episode_holes(world.walls, params, rng, buf)
        n = observe(pose, world.walls, world.landmarks, params, rng, buf)
        codes[i] = rlpr_code(buf.lines, n, split, radius, near_depth)
        wall_codes[i] = rlpr_code_by_wall(buf.lines, detected_line_ids(buf, params, n), n,
                                          split, radius, near_depth)
        lines[i] = n
    return True


def _run_codes(world: World, config: SimConfig, seed: int, poses: np.ndarray | None,
               samples: int, split: bool, near_depth: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    arrays = world_arrays(world)
    params = config.kernel_params()
    draw = poses is None
    at = np.zeros((samples, 3)) if poses is None else np.array(poses, dtype=np.float64)
    codes, lines = np.zeros(samples, np.int64), np.zeros(samples, np.int64)
    wall_codes = np.zeros(samples, np.int64)
    if not _codes(arrays, params, np.random.default_rng(seed), make_buffers(arrays, params),
                  config.robot_radius + config.start_clearance, split, config.robot_radius,
                  near_depth, at, draw, codes, wall_codes, lines):
        raise RuntimeError(f"world {world.name!r}: no collision-free start found")
    return at, codes, wall_codes, lines


def random_codes(world: World, config: SimConfig, seed: int, samples: int, *, split: bool,
                 near_depth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``samples`` random start poses of ``world`` (a ``Simulator(world, config, seed)``'s
    resets), with psi_r and the detected lines at each: (poses, codes, lines)."""
    at, codes, _, lines = _run_codes(world, config, seed, None, samples, split, near_depth)
    return at, codes, lines


def codes_at(world: World, config: SimConfig, seed: int, poses: np.ndarray, *, split: bool,
             near_depth: float) -> tuple[np.ndarray, np.ndarray]:
    """psi_r and the detected lines at the given poses, as ``Simulator(world, config, seed)``
    reset at each in turn observes them: (codes, lines)."""
    _, codes, _, lines = _run_codes(world, config, seed, poses, len(poses), split, near_depth)
    return codes, lines


def both_codes_at(world: World, config: SimConfig, seed: int, poses: np.ndarray, *,
                  split: bool, near_depth: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`codes_at`'s psi_r of the same observations twice: tau' as the paper computes it
    and by wall identity (the what-if, ``rlpr.kernels.rlpr_code_by_wall``)."""
    _, codes, wall_codes, _ = _run_codes(world, config, seed, poses, len(poses), split,
                                         near_depth)
    return codes, wall_codes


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


@dataclass(frozen=True)
class TauPrimeLoss:
    """How many of the tau' bits set with perfect lines holes turn off, at the same poses."""

    world: str
    rho: int
    samples: int  # random poses
    set_bits: int  # tau' bits set with perfect lines, over all poses
    off_by_piece: float  # share of them off under noise, tau' as in the paper (Eq. (1))
    off_by_wall: float  # the same with tau' by wall identity (the what-if)


def hole_cover(config: SimConfig) -> float | None:
    """The share of a wall the holes of ``config`` cover on average, (rho + 1) / 2 holes of
    ``hole_width`` per ``hole_unit_length`` (0.2 m / 5 m: 22 % at rho = 10, 42 % at rho = 20);
    None where this formula does not apply: perfect lines, holes per line whatever its length
    (``hole_count = "per-line"``) or holes that may overlap (``"independent"``)."""
    if config.rho is None or config.hole_count != "proportional" \
            or config.hole_placement != "separate":
        return None
    return (config.rho + 1) / 2 * config.hole_width / config.hole_unit_length


def tau_prime_losses(world: World, noisy: SimConfig, *, variant: Variant = "split",
                     near_depth: float = DEFAULT_NEAR_DEPTH, samples: int = 4000,
                     seed: int = 0) -> TauPrimeLoss:
    """Monte Carlo at ``samples`` random poses of ``world``: of the tau' bits set with perfect
    lines, the share that ``noisy`` (its rho, with its endpoint jitter) turns off, for tau' as
    the paper computes it and by wall identity. ValueError for perfect lines."""
    if noisy.rho is None:
        raise ValueError("tau_prime_losses: expected a noisy config (rho >= 0), got rho = None")
    split = variant == "split"
    clean = noisy.model_copy(update={"rho": None, "prolongation": 0.0})
    poses, before, _ = random_codes(world, clean, seed, samples, split=split,
                                    near_depth=near_depth)
    piece, wall = both_codes_at(world, noisy, seed + 1, poses, split=split,
                                near_depth=near_depth)
    mask = (1 << num_tau_prime_bits(variant)) - 1
    on = before & mask
    set_bits = sum(int(((on >> k) & 1).sum()) for k in range(num_tau_prime_bits(variant)))

    def lost(after: np.ndarray) -> float:
        off = on & ~after
        count = sum(int(((off >> k) & 1).sum()) for k in range(num_tau_prime_bits(variant)))
        return count / set_bits if set_bits else 0.0

    return TauPrimeLoss(world.name, int(noisy.rho), samples, set_bits, lost(piece), lost(wall))
