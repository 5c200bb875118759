"""psi_r reliability: the noise-free sensor agrees with itself, more holes mean more flips, and
holes turn set tau' bits off as often as they cover wall."""

from __future__ import annotations

import pytest

from repro.diagnostics import psi_r_reliability
from sim.config import SimConfig
from sim.loading import load_world


def test_perfect_lines_agree_with_themselves() -> None:
    r = psi_r_reliability(load_world("office"), SimConfig(), samples=300)
    assert r.same_psi_r == 1.0
    assert set(r.bit_flip.values()) == {0.0}


def test_reliability_falls_with_rho_and_prolongation_restores_some() -> None:
    world = load_world("office")
    low = psi_r_reliability(world, SimConfig(rho=1), samples=600)
    high = psi_r_reliability(world, SimConfig(rho=20), samples=600)
    prolonged = psi_r_reliability(world, SimConfig(rho=20, prolongation=0.05), samples=600)
    assert high.same_psi_r < low.same_psi_r < 1.0
    assert high.same_psi_r < prolonged.same_psi_r
    assert high.pieces_per_observation > low.pieces_per_observation


def test_the_compiled_sampler_makes_the_simulators_poses_and_observations() -> None:
    # the report's diagnostics draw in one compiled loop what a Simulator's resets would
    from repro.diagnostics import codes_at, random_codes
    from rlpr.kernels import rlpr_code
    from sim.simulator import Simulator

    world = load_world("loop")
    clean, noisy = SimConfig(), SimConfig(rho=10, prolongation=0.05)
    poses, codes, lines = random_codes(world, clean, 3, 40, split=True, near_depth=0.4)
    noisy_codes, noisy_lines = codes_at(world, noisy, 4, poses, split=True, near_depth=0.4)
    first, second = Simulator(world, clean, 3), Simulator(world, noisy, 4)
    for k in range(40):
        first.reset()
        second.reset((float(first.pose[0]), float(first.pose[1]), float(first.pose[2])))
        assert tuple(first.pose) == tuple(poses[k])
        for simulator, code, n in ((first, codes[k], lines[k]),
                                   (second, noisy_codes[k], noisy_lines[k])):
            assert simulator.num_lines == n
            assert rlpr_code(simulator.buffers.lines, simulator.num_lines, True,
                             simulator.config.robot_radius, 0.4) == code
    assert len(set(codes.tolist())) > 5 and (codes != noisy_codes).any()


def test_holes_turn_off_the_share_of_wall_they_cover() -> None:
    """Issue 30: a set tau' bit (one piece across a border) turns off exactly when a hole
    covers the crossing point, so as often as holes cover wall, (rho + 1) / 2 x 0.2 m / 5 m,
    whatever the region layout; tau' by wall identity (the what-if) keeps almost every one."""
    from repro.diagnostics import hole_cover, tau_prime_losses

    assert hole_cover(SimConfig()) is None
    assert hole_cover(SimConfig(rho=10)) == pytest.approx(0.22)
    assert hole_cover(SimConfig(rho=20)) == pytest.approx(0.42)
    assert hole_cover(SimConfig(rho=10, hole_count="per-line")) is None
    for world, rho in (("office", 10), ("loop", 20)):
        found = tau_prime_losses(load_world(world), SimConfig(rho=rho), samples=800)
        assert (found.world, found.rho, found.samples) == (world, rho, 800)
        assert found.set_bits > 2000
        assert found.off_by_piece == pytest.approx(hole_cover(SimConfig(rho=rho)), abs=0.03)
        assert found.off_by_wall < 0.03
    with pytest.raises(ValueError, match="expected a noisy config"):
        tau_prime_losses(load_world("office"), SimConfig(), samples=10)
