"""Issue 30, items 4 and 5: the causes that were "not analysed" (sigma = 60 %, Conf's sign)
are measured, and a report shorter than the paper's blames its scale, never line noise for a
perfect-lines result. Fast: the cause selection on hand-made diagnostics."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from repro import FULL, QUICK, jobs_for, plans
from repro.claims import correlation_within
from repro.data import EvalResult, RunData, Stat, curve_end
from repro.experiments import fig6_cause
from repro.experiments.fig8 import ConfTrend, conf_trend
from repro.plans import EvalItem, train_cost
from repro.report import causes
from rlpr.readings import get_reading
from tests.repro.test_report_causes import _diagnostics

CALIBRATED = get_reading("calibrated")
SUCCESS = "test success after 2,000 episodes, perfect lines"


def _ends(**curves: tuple[float, float, float, float]
          ) -> dict[str, dict[str, dict[str, tuple[Stat, Stat]]]]:
    """fig5's curve ends: label -> (success before, last, collisions before, last)."""
    labels = {"perfect_lines": "perfect lines", "rho_10": "rho = 10"}
    return {"fig5": {labels[k]: {"success": (Stat.of([a]), Stat.of([b])),
                                 "collision": (Stat.of([c]), Stat.of([e]))}
                     for k, (a, b, c, e) in curves.items()}}


def test_quick_scale_blames_the_short_training_not_line_noise() -> None:
    """`reproduce fig5 --quick` blamed "line noise flips psi_r" for a perfect-lines result."""
    d = _diagnostics(scale=QUICK, curve_ends=_ends(perfect_lines=(0.80, 0.88, 0.2, 0.1),
                                                   rho_10=(0.39, 0.58, 0.5, 0.3)))
    name, text = causes.cause("fig5", SUCCESS, d)
    assert name == "still learning: fig5"
    assert "quick scale: 2,000 training episodes per run, 5% of the paper's 40,000" in text
    assert ("still learning: perfect lines success 80% -> 88%, collisions 20% -> 10%; rho = 10 "
            "success 39% -> 58%, collisions 50% -> 30%.") in text
    assert "line noise" not in text and "tau'" not in text
    # every claim of a quick report gets its scale, the noisy ones and collisions too
    for what in ("test success after 2,000 episodes, rho = 10", "final collisions differ"):
        assert causes.cause("fig5", what, d)[0] == name


def test_quick_scale_names_the_scale_when_the_curves_do_not_improve() -> None:
    flat = _diagnostics(scale=QUICK, curve_ends=_ends(perfect_lines=(0.84, 0.85, 0.1, 0.1),
                                                      rho_10=(0.40, 0.41, 0.5, 0.3)))
    # the claim names perfect lines, whose curves are flat: rho = 10 learning does not count
    name, text = causes.cause("fig5", SUCCESS, flat)
    assert name == "quick scale: fig5"
    assert "still learning: rho = 10 success 40% -> 41%, collisions 50% -> 30%; and not " \
        "improving: perfect lines success 84% -> 85%" in text
    assert "not shown to be the cause" in text and "line noise" not in text
    # "rho = 1" is not "rho = 10": a claim about rho = 1 falls back to every series
    assert causes.cause("fig5", "test success after 2,000 episodes, rho = 1", flat)[0] == \
        "still learning: fig5"
    # an experiment with no curve in the folder still gets its scale
    name, text = causes.cause("fig8", "Eq. (5) wander collisions in loop", flat)
    assert name == "quick scale: fig8" and "No learning curve of fig8" in text
    assert "wander evaluations of 8 runs x 300 steps (full: 32 x 1,000)" in text


def test_full_scale_perfect_lines_never_gets_a_line_noise_cause() -> None:
    what = "test success after 40,000 episodes, perfect lines"
    flat = _diagnostics(curve_ends=_ends(perfect_lines=(0.90, 0.90, 0.01, 0.01)))
    assert causes.cause("fig5", what, flat) == causes.NOT_ANALYSED
    rising = _diagnostics(curve_ends=_ends(perfect_lines=(0.86, 0.90, 0.01, 0.01)))
    name, text = causes.cause("fig5", what, rising)
    assert name == "still learning: fig5"
    assert text.startswith("The paper's 40,000 episodes were not enough here. The test blocks")
    assert "short training" not in text
    # the noisy claims keep their measured cause
    assert causes.cause("fig5", "test success after 40,000 episodes, rho = 20", rising)[0] == \
        "line noise flips psi_r"


def _alone(alone: float, sixty: float, short_alone: float, short_sixty: float
           ) -> dict[str, tuple[Stat, Stat]]:
    short = fig6_cause.SHORT
    return {fig6_cause.NO_LANDMARKS: (Stat.of([alone - 0.05, alone + 0.05]), Stat.of([0.12])),
            fig6_cause.SIXTY: (Stat.of([sixty]), Stat.of([0.003])),
            fig6_cause.NO_LANDMARKS + short: (Stat.of([short_alone]), Stat.of([0.52])),
            fig6_cause.SIXTY + short: (Stat.of([short_sixty]), Stat.of([0.12]))}


def test_sigma_sixty_is_psi_r_alone_when_fig6_cause_measured_it() -> None:
    what = "test success after 40,000 episodes, sigma = 60 %"
    d = _diagnostics(reading_name="calibrated", reading=CALIBRATED,
                     psi_r_alone=_alone(0.74, 0.96, 0.44, 0.86), step_limits=(704, 272))
    name, text = causes.cause("fig6", what, d)
    assert name == "psi_r alone finds the goal"
    assert "reaches 74.0% (69%-79%) final test success in office, above the paper's" in text
    assert "12.0% of its test runs end at the step limit, 0.3% at sigma = 60 %" in text
    assert "from 704 to 272 steps (the steps that cover 60 m" in text
    assert "psi_r alone reaches 44.0% (52.0% time out)" in text
    assert "it still reaches 86.0%" in text and "not measured here" in text
    assert "reports no landmark" in text
    enough = dataclasses.replace(d, psi_r_alone=_alone(0.74, 0.96, 0.44, 0.70))
    assert "the step limit is the cause" in causes.cause("fig6", what, enough)[1]
    # conditions that fail: psi_r alone far below two thirds, sigma = 60 % too low, no run
    low = dataclasses.replace(d, psi_r_alone=_alone(0.34, 0.96, 0.2, 0.9))
    assert causes.cause("fig6", what, low) == causes.NOT_ANALYSED
    under = dataclasses.replace(d, psi_r_alone=_alone(0.74, 0.5, 0.44, 0.4))
    assert causes.cause("fig6", what, under) == causes.NOT_ANALYSED
    assert causes.cause("fig6", what, _diagnostics()) == causes.NOT_ANALYSED


def test_conf_sign_is_the_checkpoints_when_both_fall_with_training() -> None:
    what = "Eq. (5): higher Conf(pi') performs better (correlation of Conf with the collision"
    trend = ConfTrend({8000: (0.202, 0.836), 40000: (0.179, 0.431)}, 0.34, 0.05)
    d = _diagnostics(reading_name="calibrated", reading=CALIBRATED, conf_trend=trend)
    name, text = causes.cause("fig8", what, d)
    assert name == "Conf falls as the noisy source learns"
    assert "trained at rho = 10 (the reading's transfer_source_rho)" in text
    assert "0.202, 0.179 at 8,000, 40,000 episodes" in text
    assert "83.6% at the first checkpoint, 43.1% at the last" in text
    assert "(+0.34)" in text and "seeds only) it is +0.05" in text
    for other in (ConfTrend(trend.by_checkpoint, 0.34, 0.30),  # much left within a checkpoint
                  ConfTrend({8000: (0.17, 0.8), 40000: (0.18, 0.4)}, 0.34, 0.0),  # Conf rises
                  None):
        assert causes.cause("fig8", what, dataclasses.replace(d, conf_trend=other)) == \
            causes.NOT_ANALYSED


def test_conf_trend_separates_the_checkpoint_from_the_seeds() -> None:
    """Conf and collisions both fall with the checkpoint; within a checkpoint Conf does not
    predict collisions: the pooled correlation is positive, the within one about zero."""
    rng = np.random.default_rng(30)
    results: list[EvalResult] = []
    for k, mark in enumerate((8000, 16000, 24000)):
        for _seed in range(6):
            conf = 0.20 - 0.01 * k + rng.normal(0, 0.002)
            for world, rho in (("loop", None), ("loop", 10), ("wing", None)):
                rate = 0.8 - 0.2 * k + (0.1 if rho else 0.0) + rng.normal(0, 0.03)
                results.append((EvalItem("vote", "tabular", k, rho, world),
                                {"checkpoint": mark, "conf": conf, "collision_rate": rate}))
    results.append((EvalItem("adhoc", "grlpr", 0, None, "loop"),
                    {"checkpoint": 8000, "conf": None, "collision_rate": 1.0}))
    trend = conf_trend(results)
    assert sorted(trend.by_checkpoint) == [8000, 16000, 24000]
    assert trend.by_checkpoint[8000][1] > trend.by_checkpoint[24000][1]
    assert trend.pooled is not None and trend.pooled > 0.7
    assert trend.within is not None and abs(trend.within) < 0.3
    assert correlation_within([("a", 1.0, 2.0), ("a", 2.0, 4.0), ("b", 5.0, 1.0),
                               ("b", 6.0, 3.0)]) == pytest.approx(1.0)


def test_curve_end_compares_the_last_quarter_with_the_one_before() -> None:
    blocks = np.arange(20)
    run = RunData(0, "k", {}, blocks * 100, blocks / 20, 1 - blocks / 20, [])
    before, last = curve_end([run], "success", 0.25)
    assert (before.mean, last.mean) == pytest.approx((0.60, 0.85))
    assert curve_end([run], "collision", 0.25)[1].mean == pytest.approx(0.15)
    short = RunData(0, "k", {}, blocks[:1], blocks[:1] / 20, blocks[:1] / 20, [])
    assert curve_end([short], "success", 0.25)[0].count == 0


def test_fig6_cause_reuses_fig6s_run_and_changes_only_the_step_limit() -> None:
    assert fig6_cause.budget_step_limit(CALIBRATED) == 272
    assert fig6_cause.budget_step_limit(get_reading("first-guess")) == 400
    every = plans(FULL)
    cause, fig6 = every["fig6-cause"], every["fig6"]
    assert cause.get(fig6_cause.SIXTY).run == fig6.get("sigma = 60 %").run
    short = cause.get(fig6_cause.SIXTY + fig6_cause.SHORT).run
    assert short.train == fig6.get("sigma = 60 %").run.train
    changed = {k for k, v in short.reading.items() if CALIBRATED.model_dump(mode="json")[k] != v}
    assert changed == {"step_limit"} and short.reading["step_limit"] == 272
    assert short.train_config(0).sim.step_limit == 272
    assert cause.get(fig6_cause.NO_LANDMARKS).run.train_config(0).sim.sigma == 0.0
    # a shorter limit costs less, but not in proportion (episodes that end early)
    assert 0.6 < (train_cost(short) - 2) / (train_cost(fig6.get("sigma = 60 %").run) - 2) < 0.75
    # under first-guess the budget is its own limit: the what-if runs are the plain ones
    first = plans(FULL, "first-guess")["fig6-cause"]
    assert len({j.key for j in jobs_for([first], FULL, [0])}) == 2


def test_reproduce_offers_every_experiment_of_the_registry() -> None:
    """The command's choices are written out (importing the registry at every CLI start
    would cost its import time): a new experiment must be added there too."""
    from app.commands.reproduce import CHOICES
    from repro.registry import EXPERIMENTS

    assert set(CHOICES) - {"all", "calibration"} == set(EXPERIMENTS)
