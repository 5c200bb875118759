"""The causes in REPORT.md quote measured numbers, and each differing experiment has one."""

from __future__ import annotations

import dataclasses

import numpy as np

from rlpr.diagnostics import Reliability
from rlpr.experiments.report import causes, measured
from sim.config import SimConfig


def _diagnostics() -> measured.Diagnostics:
    def rel(same: float) -> Reliability:
        return Reliability(rho=1, prolongation=0.0, samples=10, same_psi_r=same,
                           bit_flip={"tau'(R1)": 0.25, "tau(R9)": 0.02},
                           pieces_per_observation=10.0)

    return measured.Diagnostics(
        reliability={"rho = 1": rel(0.7), "rho = 10": rel(0.3), "rho = 20": rel(0.17),
                     "rho = 20 + 5 cm": rel(0.33)},
        unseen={"rho = 10": 0.35})


def test_causes_quote_the_measurements() -> None:
    d = _diagnostics()
    name, text = causes.cause("fig5", "test success after 40,000 episodes, rho = 20", d)
    assert name == "line noise flips psi_r"
    assert "17%" in text and "33%" in text and "25%" in text
    _, text = causes.cause("fig8", "Eq. (5) wander collisions in floor", d)
    assert "35% with rho = 10" in text
    for experiment in ("fig5", "fig5-prolong", "fig6", "fig8", "conf"):
        assert "Not one of the differences" not in causes.cause(experiment, "comparable", d)[1]


def test_the_fig8_cause_quotes_the_source_world_only_when_measured() -> None:
    what = "Eq. (5) wander collisions in floor"
    assert "eq5-office" not in causes.cause("fig8", what, _diagnostics())[1]
    measured = dataclasses.replace(_diagnostics(), in_source_world=0.131)
    text = causes.cause("fig8", what, measured)[1]
    assert "collide in 13% of the runs with perfect lines (eq5-office)" in text
    assert "fig8-escape" not in text
    text = causes.cause("fig8", what, dataclasses.replace(measured, with_escape=0.268))[1]
    assert "lowers the perfect-lines collisions to 27% (fig8-escape" in text


def test_no_data_share_is_zero_when_every_code_has_data() -> None:
    everything = np.ones((1 << 13, 3), bool)
    assert measured.no_data_share(everything, "office", SimConfig(), split=True,
                                  near_depth=0.5, samples=50) == 0.0
    nothing = np.zeros((1 << 13, 3), bool)
    assert measured.no_data_share(nothing, "office", SimConfig(), split=True, near_depth=0.5,
                                  samples=50) == 1.0
