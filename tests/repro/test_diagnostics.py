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
