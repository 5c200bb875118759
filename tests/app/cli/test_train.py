"""``rlpr-lab train``: the JSON summary, the files it writes, resuming, and a clean one-line
message with exit 2 for every wrong argument (app.cli.main run in-process)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from rlpr.policy import load_policy, save_transferred
from rlpr.regions import num_bits
from rlpr.transfer import vote_transfer


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse errors exit from inside parse_args
        code = int(exit_.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def _train(out: Path, *extra: str, episodes: int = 200) -> list[str]:
    return ["train", "--world", "office", "--episodes", str(episodes), "--out", str(out),
            "--quiet", *extra]


def test_json_summary_is_the_last_line_and_the_files_exist(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code, stdout, stderr = _run(_train(out, "--grlpr", "--json", "--seed", "3"), capsys)
    assert code == 0, stderr
    result = json.loads(stdout.strip().splitlines()[-1])
    assert result["episodes"] == 200
    assert 0.0 <= result["final_success_rate"] <= 1.0
    assert 0.0 <= result["final_collision_rate"] <= 1.0
    assert result["final_success_rate"] + result["final_collision_rate"] <= 1.0 + 1e-12
    assert isinstance(result["seconds"], float) and result["seconds"] > 0
    for name in ("policy.npz", "config.json", "curves.csv", "curves.png"):
        assert (out / name).is_file(), name
    assert (out / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(out / "curves.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["episode"]) for r in rows] == [100, 200]
    config = json.loads((out / "config.json").read_text())
    assert config["world"] == "office" and config["train"]["learn"]["grlpr"] is True
    assert config["train"]["seed"] == 3
    policy = load_policy(out / "policy.npz")
    assert policy.grlpr and policy.meta["episodes"] == 200
    assert policy.table.num_rows == json.loads(stdout.splitlines()[-1])["observations"]


def test_the_progress_bar_goes_to_stderr(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    argv = [a for a in _train(tmp_path / "run", "--json", episodes=100) if a != "--quiet"]
    code, stdout, stderr = _run(argv, capsys)
    assert code == 0
    assert "training" in stderr
    assert len(stdout.strip().splitlines()) == 1
    assert json.loads(stdout)["episodes"] == 100


def test_resume_continues_the_run_as_if_never_stopped(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    whole, split = tmp_path / "whole", tmp_path / "split"
    noise = ["--rho", "2", "--sigma", "0.9", "--checkpoint-every", "100"]
    assert _run(_train(whole, *noise, episodes=300), capsys)[0] == 0
    assert _run(_train(split, *noise, episodes=100), capsys)[0] == 0
    assert (split / "checkpoints" / "policy-0000100.npz").is_file()
    assert _run(_train(split, *noise, "--resume", episodes=300), capsys)[0] == 0
    a, b = load_policy(whole / "policy.npz"), load_policy(split / "policy.npz")
    np.testing.assert_array_equal(a.table.keys[: a.table.num_rows],
                                  b.table.keys[: b.table.num_rows])
    np.testing.assert_array_equal(a.effective_q(), b.effective_q())
    assert _curves_without_seconds(whole) == _curves_without_seconds(split)


def test_a_new_run_into_a_run_s_folder_is_refused_unless_forced(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A repeated command silently replaced the run there, and left its checkpoints for a
    later --resume to pick up (its curves then jumped from 200 to 600)."""
    out = tmp_path / "run"
    assert _run(_train(out, "--checkpoint-every", "100", episodes=300), capsys)[0] == 0
    before = (out / "policy.npz").read_bytes()
    code, _, err = _run(_train(out, "--seed", "1", episodes=100), capsys)
    assert code == 2 and "holds a training run already" in err and "--force" in err
    assert (out / "policy.npz").read_bytes() == before
    assert _run(_train(out, "--seed", "1", "--force", episodes=100), capsys)[0] == 0
    assert not (out / "checkpoints").exists()  # the old run's, gone with it
    assert json.loads((out / "config.json").read_text())["train"]["seed"] == 1


def test_checkpoints_come_at_the_blocks_that_reach_each_multiple(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert _run(_train(out, "--checkpoint-every", "250", episodes=600), capsys)[0] == 0
    saved = sorted(p.name for p in (out / "checkpoints").iterdir())
    assert saved == ["policy-0000300.npz", "policy-0000500.npz"]


def test_resume_in_another_world_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The seed was compared, the world was not: an office table went on learning in loop."""
    out = tmp_path / "run"
    assert _run(_train(out, "--checkpoint-every", "100", episodes=100), capsys)[0] == 0
    argv = _train(out, "--resume", episodes=200)
    argv[argv.index("office")] = "loop"
    code, _, err = _run(argv, capsys)
    assert code == 2 and "trained in world 'office', not 'loop'" in err, err


def test_a_world_without_test_starts_and_a_narrow_corridor_trains(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """No spot 0.5 m from the walls of a 1 m corridor: the test starts stayed at (0, 0, 0), a
    wall's corner, and every test block reported 100 % collisions."""
    world = {"schema_version": 1, "name": "corridor", "landmarks": True,
             "bounds": {"xmin": 0, "ymin": 0, "xmax": 12, "ymax": 1},
             "walls": [{"start": a, "end": b, "landmark": i} for i, (a, b) in enumerate([
                 ([0, 0], [12, 0]), ([12, 0], [12, 1]), ([12, 1], [0, 1]), ([0, 1], [0, 0])])],
             "goal": [[10, 0.1], [11.9, 0.1], [11.9, 0.9], [10, 0.9]],
             "start_regions": [[[0.5, 0.1], [4, 0.1], [4, 0.9], [0.5, 0.9]]]}
    path = tmp_path / "corridor.json"
    path.write_text(json.dumps(world))
    out = tmp_path / "run"
    code, stdout, err = _run(["train", "--world", str(path), "--episodes", "300", "--out",
                              str(out), "--quiet", "--json"], capsys)
    assert code == 0, err
    with open(out / "curves.csv", newline="") as f:
        blocks = list(csv.DictReader(f))
    assert all(float(b["mean_steps"]) > 1 for b in blocks), blocks
    assert json.loads(stdout.strip().splitlines()[-1])["final_success_rate"] > 0


def _curves_without_seconds(out: Path) -> list[dict[str, str]]:
    with open(out / "curves.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k != "seconds"} for row in csv.DictReader(f)]


def _transferred_policy(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    source = tmp_path / "source"
    assert _run(_train(source, episodes=100), capsys)[0] == 0
    policy = load_policy(source / "policy.npz")
    _, codes, q = policy.rows()
    path = tmp_path / "transferred.npz"
    save_transferred(path, vote_transfer(codes, q, 1 << num_bits("eq1")), {"source": "test"})
    return path


def test_resume_of_a_transfer_initialised_grlpr_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    transferred = _transferred_policy(tmp_path, capsys)
    args = ["--grlpr", "--init-from", str(transferred), "--checkpoint-every", "100"]
    whole, split = tmp_path / "whole", tmp_path / "split"
    assert _run(_train(whole, *args, episodes=200), capsys)[0] == 0
    assert _run(_train(split, *args, episodes=100), capsys)[0] == 0
    assert _run(_train(split, *args, "--resume", episodes=200), capsys)[0] == 0
    a, b = load_policy(whole / "policy.npz"), load_policy(split / "policy.npz")
    np.testing.assert_array_equal(a.table.coarse, b.table.coarse)


def _broken_world(tmp_path: Path) -> Path:
    path = tmp_path / "broken.json"
    path.write_text('{"schema_version": 1, "name": "broken", "walls": [')
    return path


def _invalid_world(tmp_path: Path) -> Path:
    """The office with its goal moved outside the bounds: valid JSON, not a valid world."""
    from sim.loading import load_world

    data = load_world("office").model_dump(mode="json")
    data["goal"] = [[100, 100], [101, 100], [101, 101]]
    path = tmp_path / "invalid.json"
    path.write_text(json.dumps(data))
    return path


def _not_a_policy(tmp_path: Path) -> Path:
    path = tmp_path / "notes.npz"
    path.write_text("just text")
    return path


def _a_full_policy(tmp_path: Path) -> Path:
    """A training policy, not an rlpr-only (transferred) one: --init-from refuses it."""
    from rlpr.policy import save_policy
    from rlpr.qtable import new_table

    path = tmp_path / "full.npz"
    save_policy(path, new_table(8, 3, 1 << 11), {"grlpr": False})
    return path


def _a_file(tmp_path: Path) -> Path:
    path = tmp_path / "a_file"
    path.write_text("x")
    return path


# (extra arguments given the tmp folder, words the message must contain)
BAD_ARGUMENTS = {
    "rho_negative": (lambda t: ["--rho", "-1"], "--rho"),
    "rho_too_large": (lambda t: ["--rho", "101"], "--rho"),
    "rho_not_an_integer": (lambda t: ["--rho", "2.5"], "--rho"),
    "rho_with_perfect_lines": (lambda t: ["--rho", "2", "--perfect-lines"], "--rho"),
    "sigma_above_one": (lambda t: ["--sigma", "1.5"], "--sigma"),
    "sigma_nan": (lambda t: ["--sigma", "nan"], "--sigma"),
    "prolong_negative": (lambda t: ["--prolong", "-0.1"], "--prolong"),
    "epsilon_above_one": (lambda t: ["--epsilon", "2"], "--epsilon"),
    "alpha_zero": (lambda t: ["--alpha", "0"], "--alpha"),
    "variant_unknown": (lambda t: ["--variant", "eq2"], "--variant"),
    "episodes_zero": (lambda t: ["--episodes", "0"], "--episodes"),
    "episodes_negative": (lambda t: ["--episodes", "-3"], "--episodes"),
    "world_missing": (lambda t: ["--world", "no-such-world"], "no-such-world"),
    "world_broken_json": (lambda t: ["--world", str(_broken_world(t))], "broken.json"),
    "world_invalid": (lambda t: ["--world", str(_invalid_world(t))], "invalid.json"),
    "resume_without_checkpoint": (lambda t: ["--resume"], "--resume"),
    "init_from_text": (lambda t: ["--init-from", str(_not_a_policy(t))], "notes.npz"),
    "init_from_missing": (lambda t: ["--init-from", str(t / "nothing.npz")], "nothing.npz"),
    "init_from_full_policy": (lambda t: ["--init-from", str(_a_full_policy(t))], "full.npz"),
    "out_is_a_file": (lambda t: ["--out", str(_a_file(t))], "--out"),
    "out_under_a_file": (lambda t: ["--out", str(_a_file(t) / "sub")], "--out"),
    "resume_and_force": (lambda t: ["--resume", "--force"], "--force"),
    "checkpoint_every_negative": (lambda t: ["--checkpoint-every", "-5"], "--checkpoint-every"),
}


@pytest.mark.parametrize("case", sorted(BAD_ARGUMENTS))
def test_every_wrong_argument_gives_exit_2_and_one_clear_line(
        case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    make_args, words = BAD_ARGUMENTS[case]
    out = tmp_path / "run"
    argv = _train(out, episodes=10)
    extra = make_args(tmp_path)
    if "--episodes" in extra:  # replace the default, do not repeat it
        at = argv.index("--episodes")
        del argv[at: at + 2]
    if "--out" in extra:
        at = argv.index("--out")
        del argv[at: at + 2]
    code, stdout, stderr = _run(argv + extra, capsys)
    assert code == 2, (stdout, stderr)
    assert "Traceback" not in stderr
    errors = [line for line in stderr.splitlines() if "error:" in line]
    assert len(errors) == 1, stderr
    assert stderr.rstrip("\n").splitlines()[-1] == errors[0]  # the message ends the output
    assert errors[0].startswith("rlpr-lab")
    assert words in errors[0], errors[0]
    assert stdout == ""
    if case != "resume_without_checkpoint":
        assert not out.exists()  # nothing half-written


def test_a_policy_with_wrong_dtypes_is_refused_naming_the_array(tmp_path: Path) -> None:
    from rlpr.policy import POLICY_FORMAT

    path = tmp_path / "strings.npz"
    np.savez(path, format=np.array(POLICY_FORMAT), meta=np.array("{}"),
             obs_landmarks=np.zeros((1, 7), np.int32), obs_rlpr=np.array(["a"]),
             q=np.zeros((1, 3)), coarse=np.zeros((2048, 3)))
    with pytest.raises(ValueError, match="obs_rlpr: expected integers"):
        load_policy(path)
