"""psi_r reliability: the noise-free sensor agrees with itself, and more holes mean more flips."""

from __future__ import annotations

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
