"""The causes in REPORT.md quote measured numbers, follow the reading, and are left out
("not analysed") when their measured condition does not hold."""

from __future__ import annotations

import dataclasses

import numpy as np

from repro.data import Stat
from repro.diagnostics import Reliability, TauPrimeLoss
from repro.report import causes, measured
from rlpr.readings import FIRST_GUESS, get_reading
from sim.config import SimConfig


def _rel(same: float) -> Reliability:
    return Reliability(rho=1, prolongation=0.0, samples=10, same_psi_r=same,
                       bit_flip={"tau'(R1)": 0.25, "tau(R9)": 0.02}, pieces_per_observation=10.0)


def _diagnostics(**fields: object) -> measured.Diagnostics:
    base = measured.Diagnostics(
        reading_name="first-guess", reading=FIRST_GUESS,
        reliability={"rho = 1": _rel(0.7), "rho = 10": _rel(0.3), "rho = 20": _rel(0.17),
                     "rho = 20 + 5 cm": _rel(0.33), "rho = 20 + 10 cm": _rel(0.61)},
        unseen={w: {"perfect lines": 0.01, "rho = 10": share}
                for w, share in (("office", 0.02), ("loop", 0.35), ("wing", 0.4),
                                 ("annex", 0.3), ("floor", 0.52))})
    return dataclasses.replace(base, **fields)  # type: ignore[arg-type]


def test_line_noise_cause_quotes_the_measurements_and_the_reading() -> None:
    d = _diagnostics()
    name, text = causes.cause("fig5", "test success after 40,000 episodes, rho = 20", d)
    assert name == "line noise flips psi_r"
    assert "17%" in text and "33% with 5 cm" in text and "61% with 10 cm" in text
    assert "25%" in text and "per 5 m of wall" in text and "may overlap" in text
    assert "fig5)" not in text  # no table growth measured, none quoted
    grown = dataclasses.replace(d, table_growth=9.7)
    assert "9.7 times the observations" in causes.cause("fig5", "success", grown)[1]
    other = dataclasses.replace(d, reading=FIRST_GUESS.model_copy(update={
        "hole_count": "per-line", "hole_placement": "separate", "merge_collinear": True}))
    text = causes.cause("fig5", "success", other)[1]
    assert "per wall, whatever its length" in text and "kept apart" in text
    assert "joined end to end are one line" in text
    name, text = causes.cause("fig5", "final collisions differ little", d)
    assert name == "line noise flips near bits too" and "2%" in text


def test_transfer_cause_quotes_every_target_and_what_was_measured_beside() -> None:
    what = "Eq. (5) wander collisions in loop, target rho = 10, worst checkpoint"
    name, text = causes.cause("fig8", what, _diagnostics())
    assert name == "unseen psi_r in the targets"
    for world, share in (("loop", "35%"), ("wing", "40%"), ("annex", "30%"), ("floor", "52%")):
        assert f"{world}: 1% (perfect lines), {share} (rho = 10)" in text
    assert "eq5-office" not in text and "fig8-escape" not in text
    d = _diagnostics(in_source_world=0.131, with_escape={"loop": 0.05},
                     without_escape={"loop": 0.2})
    text = causes.cause("fig8", what, d)[1]
    assert "collide in 13% of the runs with perfect lines (eq5-office), where 1% of" in text
    assert "loop 5% (without: 20%)" in text
    clean = _diagnostics(unseen={w: {"perfect lines": 0.0} for w in ("loop", "wing", "annex")})
    assert causes.cause("fig8", what, clean)[0] == "collisions with data everywhere"


def test_a_cause_whose_condition_fails_is_not_given() -> None:
    d = _diagnostics(fig7_adhoc={"perfect lines": (0.2, 280.0), "rho = 10": (0.1, 290.0)},
                     adhoc_first=0.4)
    assert causes.cause("fig7", "keeps more clearance", d) == causes.NOT_ANALYSED
    assert causes.cause("fig8", "ad-hoc GRLPR worse after longer training", d) == \
        causes.NOT_ANALYSED
    busy = _diagnostics(fig7_adhoc={"perfect lines": (0.9, 80.0)}, adhoc_first=0.95)
    assert "90% of the runs, after 80 steps" in causes.cause("fig7", "clearance", busy)[1]
    assert causes.cause("fig8", "after longer training", busy)[0] == "no room for a trend"
    assert causes.cause("eq5-office", "collisions in office",
                        _diagnostics(unseen={"office": {"perfect lines": 0.3}})) == \
        causes.NOT_ANALYSED
    assert causes.cause("transfer-init", "beats", d) == causes.NOT_ANALYSED
    assert causes.cause("conf", "Conf(pi') increases over training, perfect lines", d) == \
        causes.NOT_ANALYSED


def test_fig6_causes_follow_the_seed_ranges() -> None:
    ordered = {"sigma = 95 %": Stat.of([0.9, 0.95]), "sigma = 60 %": Stat.of([0.6, 0.7])}
    assert causes.cause("fig6", "success falls as sigma falls",
                        _diagnostics(fig6_success=ordered)) == causes.NOT_ANALYSED
    overlapping = {"sigma = 60 %": Stat.of([0.55, 0.7]), "sigma = 40 %": Stat.of([0.6, 0.76])}
    name, text = causes.cause("fig6", "success falls as sigma falls",
                              _diagnostics(fig6_success=overlapping))
    assert name == "seed spread at low sigma" and "Not resolved by 2 seeds" in text
    apart = {"sigma = 60 %": Stat.of([0.5, 0.55]), "sigma = 40 %": Stat.of([0.7, 0.8])}
    assert causes.cause("fig6", "success falls", _diagnostics(fig6_success=apart))[0] == \
        "sigma order not explained"
    high = {"sigma = 95 %": Stat.of([0.02]), "sigma = 40 %": Stat.of([0.07])}
    name, text = causes.cause("fig6", "collisions negligible", _diagnostics(fig6_collisions=high))
    assert name == "collisions near the criterion" and "7.0% at sigma = 40 %" in text


def test_conf_causes_quote_the_runs() -> None:
    d = _diagnostics(conf_end={"perfect lines": Stat.of([0.34]), "rho = 10": Stat.of([0.17])},
                     noisy_source_success=Stat.of([0.2]), noisy_source_rows=(1200.0, 9800.0))
    name, text = causes.cause("conf", "Conf(pi') of Eq. (5) at the end of training, rho = 10", d)
    assert name == "Conf's scale" and "0.50 times its perfect-lines value (paper: 0.53)" in text
    name, text = causes.cause("conf", "Conf(pi') increases over training, rho = 10", d)
    assert name == "a tabular source under noise"
    assert "20.0% final test success" in text and "1,200 observations" in text
    assert "9,800 at the end" in text


def test_no_data_share_is_zero_when_every_code_has_data() -> None:
    everything = np.ones((1 << 13, 3), bool)
    assert measured.no_data_share(everything, "office", SimConfig(), split=True,
                                  near_depth=0.5, samples=50) == 0.0
    nothing = np.zeros((1 << 13, 3), bool)
    assert measured.no_data_share(nothing, "office", SimConfig(), split=True, near_depth=0.5,
                                  samples=50) == 1.0


def _losses(share: float) -> dict[int, list[TauPrimeLoss]]:
    return {rho: [TauPrimeLoss(world, rho, 100, 500, share * (rho + 1) / 11, 0.01)
                  for world in ("office", "loop", "wing", "annex")] for rho in (10, 20)}


def test_target_noise_cause_is_holes_over_the_crossing_point() -> None:
    """Issue 30: fig8's collisions at target rho = 10 and 20 are explained by the holes that
    turn set tau' bits off (the formula, the Monte Carlo, eq5-cause's what-if), not by the
    region layout; rho = 1 and perfect lines keep their own cause."""
    what = "Eq. (5) wander collisions in loop, target rho = 10, worst checkpoint"
    by_wall = {"loop": {"piece": Stat.of([0.56]), "wall": Stat.of([0.09])},
               "": {"piece": Stat.of([0.55, 0.6]), "wall": Stat.of([0.05, 0.1])}}
    calibrated = get_reading("calibrated")
    d = _diagnostics(reading_name="calibrated", reading=calibrated, tau_prime_losses=_losses(0.22),
                     by_wall=by_wall)
    name, text = causes.cause("fig8", what, d)
    assert name == "holes turn tau' off"
    assert "(rho + 1) / 2 x 0.2 m / 5 m = 22% at rho = 10, 42% at rho = 20" in text
    assert "Measured at 4000 random poses per world under `calibrated`" in text
    assert "office 22.0%, loop 22.0%" in text and "loop 42.0%" in text
    assert "by wall identity office 1.0%" in text
    assert "loop 56.0% -> 9.0%" in text and "not the paper's" in text
    assert "layout" not in text.replace("whatever the region layout", "")
    assert causes.cause("fig8", what.replace("10", "20"), d)[0] == "holes turn tau' off"
    for other in ("target rho = 1, worst", "target perfect lines, worst"):
        assert causes.cause("fig8", f"Eq. (5) wander collisions in loop, {other}", d)[0] != name
    alone = dataclasses.replace(d, by_wall={})
    assert "eq5-cause, which runs the same policies" in causes.cause("fig8", what, alone)[1]
    # a condition that fails gives no such cause: rare losses, or a what-if that does not help
    assert causes.cause("fig8", what, dataclasses.replace(d, tau_prime_losses=_losses(0.02))
                        )[0] != name
    worse = {"": {"piece": Stat.of([0.5]), "wall": Stat.of([0.6])}}
    assert causes.cause("fig8", what, dataclasses.replace(d, by_wall=worse))[0] != name
    # the line-noise cause names the same mechanism at its measured frequency
    text = causes.cause("fig5", "test success after 40,000 episodes, rho = 20", d)[1]
    assert "exactly when a hole covers the point" in text and "(the share of wall" in text
