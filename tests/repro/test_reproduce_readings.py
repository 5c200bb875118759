"""``rlpr-lab reproduce --reading``: a run's config names its reading, keys follow it, two
readings share one folder and get one report column each."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import rlpr.readings
from app.cli import main
from repro import FULL, QUICK, jobs_for, plans
from repro.configs import RunConfig, SimSettings
from rlpr.readings import DEFAULT_READING, FIRST_GUESS, READINGS, Reading, get_reading
from sim.config import SimConfig

OTHER = "test-turn20"  # a second reading for the tests: 20 degree turns, Fig. 8 source at rho 10


@pytest.fixture
def other_reading(monkeypatch: pytest.MonkeyPatch) -> Reading:
    reading = FIRST_GUESS.model_copy(update={"turn_angle_deg": 20.0, "transfer_source_rho": 10})
    monkeypatch.setitem(READINGS, OTHER, reading)
    return reading


def test_a_run_config_holds_the_reading_and_only_the_experiments_settings() -> None:
    run = plans(FULL)["fig5"].get("rho = 10").run
    dump = run.model_dump()
    assert set(dump) == {"world", "reading", "train", "checkpoints", "conf_every"}
    default = get_reading(DEFAULT_READING)  # plans() without a reading: the default's
    assert dump["reading"] == default.model_dump(mode="json")
    assert set(dump["train"]) == {"episodes", "test_every", "variant", "sim", "learn"}
    assert set(dump["train"]["sim"]) == set(SimSettings.model_fields)
    assert dump["train"]["learn"] == {"grlpr": True}
    full = run.train_config(seed=3)
    assert (full.seed, full.sim.rho, full.near_depth) == (3, 10, default.near_depth)
    assert full.sim == default.sim(rho=10)
    # a partial reading is completed, an invalid one refused
    assert RunConfig.model_validate({**dump, "reading": {}}).reading == dump["reading"]
    with pytest.raises(ValueError, match="turn_angle_deg"):
        RunConfig.model_validate({**dump, "reading": {"turn_angle_deg": 90}})


def test_keys_do_not_change_when_a_sim_field_with_a_default_is_added(
        monkeypatch: pytest.MonkeyPatch) -> None:
    every = list(plans(FULL).values())
    before = [j.key for j in jobs_for(every, FULL, [0, 1])]

    class Wider(SimConfig):
        """SimConfig with one more field, as a later version might have."""

        new_knob: float = 0.5

    monkeypatch.setattr(rlpr.readings, "SimConfig", Wider)
    run = every[0].series[0].run
    assert run.train_config(0).sim.new_knob == 0.5  # type: ignore[attr-defined]
    after = [j.key for j in jobs_for(list(plans(FULL).values()), FULL, [0, 1])]
    assert after == before
    # a key that hashed the full TrainConfig (as before readings) would have changed
    full = run.train_config(0).model_dump(mode="json", serialize_as_any=True)
    assert "new_knob" in full["sim"]


def test_two_readings_give_distinct_keys_and_share_runs_only_within_one(
        other_reading: Reading) -> None:
    ours, theirs = plans(QUICK, "first-guess"), plans(QUICK, OTHER)
    keys = {name: {j.key for j in jobs_for([ours[name]], QUICK, [0])} for name in ours}
    other = {name: {j.key for j in jobs_for([theirs[name]], QUICK, [0])} for name in theirs}
    assert all(keys.values()) and all(other.values())
    ours_all, theirs_all = set().union(*keys.values()), set().union(*other.values())
    assert not ours_all & theirs_all
    # under each reading fig8's Eq. (5) source is conf's run at its transfer_source_rho
    assert ours["fig8"].get("tabular").run == ours["conf"].get("perfect lines").run
    assert theirs["fig8"].get("tabular").run == theirs["conf"].get("rho = 10").run
    for name in ("eq5-office", "transfer-init"):
        source = theirs[name].series[0].run
        assert source.train.sim.rho == 10 and source.train.learn.grlpr is False
        assert source == theirs["fig8"].get("tabular").run
    assert theirs["fig8-escape"].series[0].run.train.sim.rho == 10
    assert [s.run.train.sim.rho for s in theirs["conf"].series] == [None, 10]
    both = jobs_for([*ours.values(), *theirs.values()], QUICK, [0])
    assert len(both) == len(ours_all) + len(theirs_all)


def test_unknown_reading_is_a_one_line_error(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reproduce", "conf", "--quick", "--out", str(tmp_path / "x"),
                 "--reading", "nope"]) == 2
    err = capsys.readouterr().err
    assert err == ("rlpr-lab: error: --reading: unknown reading 'nope': expected one of "
                   f"{', '.join(READINGS)}\n")
    assert not (tmp_path / "x").exists()
    with pytest.raises(SystemExit):
        main(["reproduce", "--help"])
    assert "first-guess" in capsys.readouterr().out


@pytest.mark.slow
def test_two_readings_in_one_folder(tmp_path: Path, other_reading: Reading,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    """conf at quick scale under two readings: four runs, two columns, two figure folders."""
    out = tmp_path / "two"
    assert main(["reproduce", "conf", "--quick", "--seeds", "1", "--out", str(out),
                 "--workers", "1", "--quiet", "--reading", "first-guess",
                 "--reading", OTHER]) == 0
    assert capsys.readouterr().out.startswith("4 job(s) run, 0 reused")
    configs = [json.loads(p.read_text()) for p in out.glob("runs/*/config.json")]
    assert len(configs) == 4
    turns = sorted(c["run"]["reading"]["turn_angle_deg"] for c in configs)
    assert turns == [10.0, 10.0, 20.0, 20.0]
    for c in configs:  # config.json records the full TrainConfig the run was trained with
        angle = math.radians(c["run"]["reading"]["turn_angle_deg"])
        assert c["train_config"]["sim"]["turn_angle"] == pytest.approx(angle)
    report = (out / "REPORT.md").read_text()
    assert (f"| experiment | claim | paper | ours: first-guess | ours: {OTHER} | criterion | "
            "status |") in report
    rows = [line for line in report.splitlines() if line.startswith("| conf |")]
    assert len(rows) == 5 and all(len(row.split(" | ")) == 7 for row in rows)
    assert "not finished" not in "".join(rows)
    assert f"`{OTHER}`: differs from `first-guess` in turn_angle_deg = 20.0" in report
    assert "## Where the readings disagree" in report
    for name in ("first-guess", OTHER):
        assert (out / name / "conf" / "conf.png").is_file()
        assert f"({name}/conf/conf.png)" in report
    # one reading alone reuses its runs; its report has one column
    assert main(["reproduce", "conf", "--quick", "--seeds", "1", "--out", str(out),
                 "--quiet", "--reading", OTHER]) == 0
    assert capsys.readouterr().out.startswith("0 job(s) run, 2 reused")
    report = (out / "REPORT.md").read_text()
    assert f"| experiment | claim | paper | ours: {OTHER} | criterion | status |" in report
    assert "## Where the readings disagree" not in report
