"""``--reading NAME`` on train, evaluate and transfer, and ``rlpr-lab readings``: a run follows
the reading it names, the files record it, and an unknown name is a one-line error."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from app.cli import main
from rlpr import readings
from rlpr.policy import load_policy
from rlpr.readings import DEFAULT_READING, Reading


@pytest.fixture
def two_readings(monkeypatch: pytest.MonkeyPatch) -> tuple[str, str]:
    """The default reading and another one (a 20-degree turn, merged lines)."""
    other = Reading(turn_angle_deg=20.0, merge_collinear=True, near_depth=0.4)
    monkeypatch.setitem(readings.READINGS, "test-other", other)
    return DEFAULT_READING, "test-other"


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exit_:
        code = int(exit_.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def _train(out: Path, *extra: str) -> list[str]:
    return ["train", "--world", "office", "--episodes", "200", "--out", str(out), "--quiet",
            "--variant", "split", *extra]


def test_train_follows_and_records_its_reading(two_readings: tuple[str, str], tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    default, other = two_readings
    for name in (default, other):
        code, _, err = _run(_train(tmp_path / name, "--reading", name, "--rho", "3"), capsys)
        assert code == 0, err
        meta = load_policy(tmp_path / name / "policy.npz").meta
        reading = readings.get_reading(name)
        sim = meta["train_config"]["sim"]
        assert meta["reading"] == name
        assert math.isclose(sim["turn_angle"], math.radians(reading.turn_angle_deg))
        assert sim["merge_collinear"] == reading.merge_collinear and sim["rho"] == 3
        assert meta["train_config"]["near_depth"] == reading.near_depth
    code, _, err = _run(_train(tmp_path / "x"), capsys)
    assert code == 0 and load_policy(tmp_path / "x" / "policy.npz").meta["reading"] == default


def test_evaluate_and_transfer_switch_the_reading(two_readings: tuple[str, str], tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    default, other = two_readings
    assert _run(_train(tmp_path / "run"), capsys)[0] == 0
    policy = tmp_path / "run" / "policy.npz"
    evaluate = ["evaluate", "--policy", str(policy), "--world", "loop", "--mode", "wander",
                "--runs", "2", "--steps", "50", "--json"]
    own = json.loads(_run(evaluate, capsys)[1].splitlines()[-1])
    switched = json.loads(_run([*evaluate, "--reading", other], capsys)[1].splitlines()[-1])
    assert own["reading"] == default and switched["reading"] is None  # regions stay the policy's
    assert own["mean_distance"] != switched["mean_distance"]
    code, _, err = _run(["transfer", "--policy", str(policy), "--out", str(tmp_path / "t"),
                         "--reading", other], capsys)
    assert code == 0, err
    meta = load_policy_meta(tmp_path / "t" / "policy.npz")
    assert meta["reading"] == other and meta["train_config"]["sim"]["merge_collinear"] is True
    transferred = [*evaluate[:2], str(tmp_path / "t" / "policy.npz"), *evaluate[3:]]

    def distance(*extra: str) -> float:
        return json.loads(_run([*transferred, *extra], capsys)[1].splitlines()[-1])[
            "mean_distance"]

    recorded = distance()  # the reading recorded in the file is the one it drives under
    assert recorded == distance("--reading", other) != distance("--reading", default)


def load_policy_meta(path: Path) -> dict:
    from rlpr.evaluation import load_any_policy_with_meta

    return load_any_policy_with_meta(path)[1]


def test_an_unknown_reading_is_one_line(capsys: pytest.CaptureFixture[str],
                                        tmp_path: Path) -> None:
    code, _, err = _run(_train(tmp_path / "r", "--reading", "nope"), capsys)
    assert code == 2
    assert "--reading: invalid choice: 'nope'" in err and "Traceback" not in err


def test_readings_lists_every_reading_and_marks_the_default(
        two_readings: tuple[str, str], capsys: pytest.CaptureFixture[str]) -> None:
    default, other = two_readings
    code, out, _ = _run(["readings"], capsys)
    assert code == 0
    head = out.splitlines()[0]
    assert f"{default} (default)" in head and other in head
    assert any(line.split()[:1] == ["turn_angle_deg"] and "20" in line.split()
               for line in out.splitlines())
    data = json.loads(_run(["readings", "--json"], capsys)[1])
    assert Reading.model_validate(data[other]) == readings.get_reading(other)
