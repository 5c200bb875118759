"""``rlpr-lab transfer`` and ``rlpr-lab evaluate`` end to end (in-process, through app.cli.main).

A small GRLPR policy is trained once (4000 episodes of office); the commands' JSON last lines
are checked against the library functions, and every user error exits 2 with one line.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from rlpr.policy import load_policy, load_transferred, save_policy
from rlpr.transfer import policy_confidence, vote_transfer, weighted_transfer


@pytest.fixture(scope="module")
def trained(office_policy: Path) -> Path:
    """policy.npz of 4000 GRLPR episodes in office (seed 0; tests/conftest.py)."""
    return office_policy


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def last_json(out: str) -> dict:
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.slow(seconds=8)
@pytest.mark.parametrize("method", ["vote", "weighted"])
def test_transfer_json(method: str, trained: Path, tmp_path: Path,
                       capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(capsys, "transfer", "--policy", str(trained), "--method", method,
                           "--out", str(tmp_path / "t"), "--json")
    assert code == 0
    result = last_json(out)
    source = load_policy(trained)
    _, codes, _ = source.rows()
    transfer = vote_transfer if method == "vote" else weighted_transfer
    expected = transfer(codes, source.effective_q(), 2048)
    assert result["observations"] == source.table.num_rows == codes.shape[0]
    assert result["conf"] > 0
    assert result["conf"] == pytest.approx(policy_confidence(expected.q))
    assert result["codes_with_data"] == int(expected.has_data.any(axis=1).sum())
    assert f"Conf(pi') = {result['conf']:.3f}" in out
    policy, meta = load_transferred(tmp_path / "t" / "policy.npz")
    np.testing.assert_array_equal(policy.q, expected.q)
    np.testing.assert_array_equal(policy.support, expected.support)
    assert meta["kind"] == "rlpr-only" and meta["method"] == method
    assert meta["variant"] == "eq1" and meta["num_actions"] == 3
    assert meta["source"] == str(trained) and meta["conf"] == result["conf"]


@pytest.mark.slow(seconds=8)
def test_evaluate_goal_and_wander(trained: Path, tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    run_cli(capsys, "transfer", "--policy", str(trained), "--out", str(tmp_path / "t"))
    goal = last_json(run_cli(capsys, "evaluate", "--policy", str(trained), "--world", "office",
                             "--mode", "goal", "--json")[1])
    assert {"success_rate", "collision_rate", "timeout_rate", "mean_steps",
            "mean_clearance"} <= set(goal)
    assert goal["kind"] == "grlpr" and goal["runs"] == 32 and goal["success_rate"] > 0.25
    argv = ["evaluate", "--policy", str(tmp_path / "t" / "policy.npz"), "--world", "floor",
            "--mode", "wander", "--rho", "10", "--runs", "6", "--steps", "300", "--seed", "3",
            "--json"]
    code, out, _ = run_cli(capsys, *argv)
    assert code == 0
    wander = last_json(out)
    assert {"collision_rate", "mean_clearance", "mean_distance", "mean_steps",
            "middle_band_share"} <= set(wander)
    assert wander["kind"] == "rlpr-only" and wander["rho"] == 10 and wander["steps"] == 300
    assert wander["mean_distance"] > 0 and wander["mean_clearance"] > 0.25
    assert "collisions" in out.splitlines()[1]
    again = run_cli(capsys, *argv)[1]
    assert again.splitlines()[-1] == out.splitlines()[-1]  # same seed, same JSON


def test_evaluate_writes_trajectories(trained: Path, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    picture = tmp_path / "pics" / "wander.svg"
    code, out, _ = run_cli(capsys, "evaluate", "--policy", str(trained), "--world",
                           "office-nolandmarks", "--mode", "wander", "--runs", "3", "--steps",
                           "200", "--trajectories", str(picture), "--json")
    assert code == 0
    result = last_json(out)
    assert result["trajectories"] == str(picture)
    assert "<svg" in picture.read_text()
    data = json.loads(Path(result["trajectories_json"]).read_text())
    assert data["world"] == "office-nolandmarks" and len(data["runs"]) == 3


def _error_cases(trained: Path, tmp: Path) -> list[list[str]]:
    garbage = tmp / "garbage.npz"
    garbage.write_bytes(b"\x00" * 64)
    a_file = tmp / "a-file"
    a_file.write_text("x")
    run_cli_dir = tmp / "t"
    return [
        ["evaluate", "--policy", str(tmp / "missing.npz"), "--world", "office"],
        ["evaluate", "--policy", str(garbage), "--world", "office"],
        ["evaluate", "--policy", str(trained), "--world", "no-such-world"],
        ["evaluate", "--policy", str(trained), "--trajectories", str(tmp / "x.jpg")],
        ["evaluate", "--policy", str(trained), "--runs", "0"],
        ["evaluate", "--policy", str(trained), "--sigma", "2"],
        ["evaluate", "--policy", str(trained), "--escape-actions"],
        ["evaluate", "--policy", str(trained), "--mode", "fly"],
        ["transfer", "--policy", str(garbage), "--out", str(run_cli_dir)],
        ["transfer", "--policy", str(run_cli_dir / "policy.npz"), "--out", str(tmp / "t2")],
        ["transfer", "--policy", str(trained), "--out", str(a_file)],
        ["transfer", "--policy", str(trained), "--method", "mean", "--out", str(tmp / "t3")],
        ["transfer", "--policy", str(trained), "--out", str(a_file / "sub")],
        ["transfer", "--policy", str(_a_run(tmp)), "--out", str(tmp / "run")],
    ]


def _a_run(tmp: Path) -> Path:
    """A training run's folder: transferring into it would replace its learned policy."""
    run = tmp / "run"
    run.mkdir()
    (run / "config.json").write_text("{}")
    (run / "policy.npz").write_bytes(b"the learned one")
    return run / "policy.npz"


def test_user_errors_exit_2_with_one_line(trained: Path, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli(capsys, "transfer", "--policy", str(trained), "--out",
                   str(tmp_path / "t"))[0] == 0
    for argv in _error_cases(trained, tmp_path):
        try:
            code, out, err = run_cli(capsys, *argv)
        except SystemExit as exit_:  # argparse rejects choices itself
            code = int(exit_.code or 0)
            out, err = capsys.readouterr()
            err = err.strip().splitlines()[-1]
        assert code == 2, argv
        assert out == "", argv
        assert err.startswith("rlpr-lab") and "error:" in err, argv
        assert len(err.strip().splitlines()) == 1, (argv, err)
        assert "Traceback" not in err
    assert (tmp_path / "run" / "policy.npz").read_bytes() == b"the learned one"


def test_evaluate_in_a_world_without_test_starts_uses_random_ones(
        trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """train takes such a world; evaluate's default refused it ('has no test starts')."""
    world = json.loads((Path(__file__).resolve().parents[3] / "worlds" / "office.json").read_text())
    world.update(name="office-free", test_starts=[])
    path = tmp_path / "office-free.json"
    path.write_text(json.dumps(world))
    code, out, err = run_cli(capsys, "evaluate", "--policy", str(trained), "--world", str(path),
                             "--runs", "8", "--json")
    assert code == 0, err
    assert last_json(out)["starts"] == "random"


def test_evaluate_s_step_limit_is_the_policy_s(
        trained: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The help said 400, and the runs went to SimConfig's 704 whatever the policy had: a
    first-guess run (400 steps) was judged at 704."""
    policy = load_policy(trained)
    meta = dict(policy.meta)
    meta["train_config"] = {**meta["train_config"],
                            "sim": {**meta["train_config"]["sim"], "step_limit": 400}}
    first_guess = tmp_path / "first-guess.npz"
    save_policy(first_guess, policy.table, meta)
    for path, limit in ((trained, 704), (first_guess, 400)):
        code, out, _ = run_cli(capsys, "evaluate", "--policy", str(path), "--runs", "2",
                               "--json")
        assert code == 0 and last_json(out)["steps"] == limit
