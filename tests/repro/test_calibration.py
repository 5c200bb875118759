"""The calibration study: its design, its selection rule, and the pipeline at quick scale."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from repro.calibration.atlas import write_atlas
from repro.calibration.design import (
    BASE,
    OAT_LEVELS,
    combined_readings,
    eligible,
    one_at_a_time,
    random_design,
    screen_design,
)
from repro.calibration.study import QUICK, Claims, run_study
from repro.sweep import open_executor
from rlpr.readings import (
    DEFAULT_READING,
    FIRST_GUESS,
    Reading,
    get_reading,
    reading_names,
    reading_of,
)
from rlpr.training import TrainConfig
from sim.config import SimConfig


def test_the_default_reading_is_what_the_configs_default_to() -> None:
    reading = get_reading(DEFAULT_READING)
    train = TrainConfig()
    assert reading.sim() == SimConfig()
    assert reading.learn() == train.learn
    assert reading.near_depth == train.near_depth
    assert reading_of(SimConfig(), train.near_depth, train.learn,
                      reading.transfer_source_rho) == reading


def test_first_guess_is_selectable_and_complete() -> None:
    assert "first-guess" in reading_names()
    sim = get_reading("first-guess").sim(rho=10)
    assert math.isclose(sim.turn_angle, math.radians(10)) and sim.rho == 10
    assert sim.hole_placement == "independent" and not sim.merge_collinear
    with pytest.raises(ValueError, match="unknown reading 'nope': expected one of"):
        get_reading("nope")


def test_readings_stay_inside_the_papers_words() -> None:
    with pytest.raises(ValueError, match="turn_angle_deg"):
        Reading(turn_angle_deg=40)
    with pytest.raises(ValueError, match="reward_collision"):
        Reading(reward_collision=0.5)


def test_the_screen_has_at_least_60_distinct_valid_readings() -> None:
    design = screen_design()
    assert len(design) >= 60
    assert len({c.reading for c in design}) == len(design)
    assert len({c.name for c in design}) == len(design)


def test_one_at_a_time_moves_exactly_one_field_of_the_base() -> None:
    oat = one_at_a_time()
    assert oat[0].reading == BASE and eligible(BASE)
    assert len(oat) == 1 + sum(len(v) for v in OAT_LEVELS.values())
    for candidate in oat[1:]:
        assert list(candidate.reading.changes(BASE)) == [candidate.dimension]
    independent = next(c for c in oat if c.name == "oat-hole_placement-independent")
    assert independent.reading == FIRST_GUESS and not eligible(independent.reading)


def test_the_random_design_is_seeded_stratified_and_eligible() -> None:
    a, b = random_design(), random_design()
    assert [c.reading for c in a] == [c.reading for c in b]
    assert all(eligible(c.reading) for c in a)
    turns = sorted(c.reading.turn_angle_deg for c in a)  # one per 0.5-degree stratum
    assert all(5 + 0.5 * i <= t <= 5 + 0.5 * (i + 1) + 0.01 for i, t in enumerate(turns))
    assert {c.reading.merge_collinear for c in a} == {False, True}


def test_combined_readings_take_the_best_levels_of_the_most_improving_fields() -> None:
    losses = {c.name: 1.0 for c in one_at_a_time()}
    losses["oat-turn_angle_deg-20"] = 0.4
    losses["oat-turn_angle_deg-25"] = 0.5
    losses["oat-merge_collinear-true"] = 0.6
    losses["oat-forward_step-0.2"] = 0.9
    losses["oat-hole_placement-independent"] = 0.1  # not eligible: never combined
    combined = {c.name: c.reading for c in combined_readings(losses)}
    assert set(combined) == {"combined-2", "combined-3"}
    assert combined["combined-2"].changes(BASE) == {"turn_angle_deg": 20.0,
                                                    "merge_collinear": True}
    assert combined["combined-3"].changes(BASE) == {"turn_angle_deg": 20.0,
                                                    "merge_collinear": True,
                                                    "forward_step": 0.2}


def test_the_loss_is_the_sum_of_shortfalls() -> None:
    assert Claims((0.99, 0.96, 0.95), 0.0).loss == 0.0
    assert Claims((0.90, 0.80, 0.50), 0.12).loss == pytest.approx(0.05 + 0.15 + 0.45 + 0.10)
    better = Claims((0.99, 0.97, 0.96), 0.0).rank_key("b")
    assert better < Claims((0.96, 0.96, 0.96), 0.0).rank_key("a")  # tie: higher mean success


@pytest.mark.slow(seconds=35)
def test_the_quick_study_runs_ranks_records_and_resumes(tmp_path: Path) -> None:
    with open_executor(2) as executor:
        study = run_study(tmp_path, executor, QUICK, progress=False)
    assert study.winner is not None and eligible(study.winner.reading)
    record = json.loads((tmp_path / "study.json").read_text())
    screen, *rest = record["rungs"]
    assert len(screen["ranking"]) >= 6
    losses = [r["loss"] for r in screen["ranking"]]
    assert losses == sorted(losses)
    assert screen["selected_for_next"] == [r["name"] for r in screen["ranking"]
                                           if r["eligible"]][:QUICK.rungs[1].keep]
    assert record["winner"] == rest[-1]["ranking"][0]["name"]
    done = list((tmp_path / "jobs").glob("*/done.json"))
    assert done and all("core_seconds" in json.loads(p.read_text()) for p in done)
    ran: list[int] = []
    again = run_study(tmp_path, None, QUICK, runner=lambda jobs: ran.append(len(jobs)))
    assert again.winner == study.winner  # resumed from done.json: every job was there
    assert record == json.loads((tmp_path / "study.json").read_text())
    files = write_atlas(tmp_path, tmp_path / "atlas", QUICK)
    with open(tmp_path / "atlas" / "atlas.csv", newline="") as f:
        atlas = list(csv.DictReader(f))
    reached = [(r["name"], rung["name"]) for rung in record["rungs"] for r in rung["ranking"]]
    assert sorted((r["reading"], r["rung"]) for r in atlas) == sorted(reached)
    for row in atlas:  # every figure of every reading: nothing dropped
        assert row["fig5_success_rho20"] != "" and row["eq5_loop_rho10_collision_rate"] != ""
    assert {p.name for p in files} >= {"sensitivity.png", "halving.png", "jobs.csv"}
