"""rlpr/evaluation.py and rlpr/trajectories.py: goal and wander runs of every kind of policy.

A small GRLPR policy is trained once (4000 episodes of office, a few seconds); the compiled
evaluation loop is checked against the training test block, the middle band against
hand-computed corridors, and the metrics against invariants (clearance, distance, rates).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rlpr.episodes import greedy_episodes, new_stats
from rlpr.evaluation import (
    MIDDLE_BAND,
    NOT_IN_CORRIDOR,
    OFF_CENTRE,
    EvalConfig,
    EvalParams,
    LoadedPolicy,
    band_state,
    evaluate,
    evaluation_episodes,
    load_any_policy,
    load_any_policy_with_meta,
    new_record,
)
from rlpr.policy import save_transferred
from rlpr.qtable import new_table
from rlpr.training import TrainConfig, repr_params
from rlpr.trajectories import plot_trajectories, save_trajectories_json, trajectories_data
from rlpr.transfer import vote_transfer
from sim.arrays import world_arrays
from sim.config import COLLISION, GOAL, TIMEOUT, SimConfig
from sim.kernels.sensing import make_buffers
from sim.loading import load_world

SIM = SimConfig()
RADIUS = SIM.robot_radius


@pytest.fixture(scope="module")
def trained(office_policy: Path) -> Path:
    """policy.npz of 4000 GRLPR episodes in office (seed 0; tests/conftest.py)."""
    return office_policy


@pytest.fixture(scope="module")
def transferred(trained: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The Eq. (5) transfer of ``trained`` as an rlpr-only file."""
    policy = load_any_policy(trained)
    n = policy.table.num_rows
    codes = policy.table.keys[:n, -1].astype(np.int64)
    q = policy.table.values[:n] + policy.table.coarse[codes]
    path = tmp_path_factory.mktemp("transferred") / "transferred.npz"
    save_transferred(path, vote_transfer(codes, q, 2048), {"variant": "eq1", "num_actions": 3})
    return path


def random_policy() -> LoadedPolicy:
    """An all-zero table: every Q ties, so greedy picks uniformly at random."""
    return LoadedPolicy(new_table(SIM.num_rays + 1, 3, 2048, rows=16), True, "eq1", "grlpr")


# --- the compiled loop --------------------------------------------------------------------


def test_goal_mode_is_the_training_test_block(trained: Path) -> None:
    """Same draws as rlpr.episodes.greedy_episodes: same statuses and steps, run by run."""
    policy = load_any_policy(trained)
    world = load_world("office")
    evaluation = evaluate(policy, world, SIM, EvalConfig(mode="goal", seed=5))
    arrays, params = world_arrays(world), SIM.kernel_params()
    stats = new_stats(32)
    greedy_episodes(arrays, params, repr_params(TrainConfig()), True, np.random.default_rng(5),
                    make_buffers(arrays, params), policy.table, arrays.test_starts, stats)
    np.testing.assert_array_equal(evaluation.record.status, stats.status)
    np.testing.assert_array_equal(evaluation.record.steps, stats.steps)


def _corridor() -> np.ndarray:
    return np.array([[-5.0, 0.0, 5.0, 0.0], [-5.0, 2.0, 5.0, 2.0]])


@pytest.mark.parametrize(
    ("y", "theta", "expected"),
    [
        (1.0, 0.0, MIDDLE_BAND),  # L = R = 1
        (0.7, 0.0, MIDDLE_BAND),  # L 1.3, R 0.7: |0.6| < 2/3
        (1.2, math.pi, MIDDLE_BAND),  # heading -x, left is -y: L 1.2, R 0.8: |0.4| < 2/3
        (0.6, math.pi, OFF_CENTRE),  # heading -x: L 0.6, R 1.4: |0.8| >= 2/3
        (0.5, 0.0, OFF_CENTRE),  # L 1.5, R 0.5: |1.0| >= 2/3
        (1.6, math.pi, OFF_CENTRE),  # heading -x: left is -y: L 1.6, R 0.4
        (1.0, math.pi / 2, NOT_IN_CORRIDOR),  # heading along +y: the sides see nothing
    ],
)
def test_middle_band_by_hand(y: float, theta: float, expected: int) -> None:
    walls = _corridor()
    ep = EvalParams(False, 10, 1.0 / 3.0, 4.0)
    state = band_state(np.array([0.0, y, theta]), walls, np.arange(2), ep)
    assert state == expected


def test_wander_does_not_stop_at_the_goal() -> None:
    """A start inside the goal region: goal mode ends at once, wander mode goes on."""
    world = load_world("office")
    arrays, params = world_arrays(world), SIM.kernel_params()
    start = np.array([[7.0, 9.0, math.pi / 2]])  # inside the goal (6..8, 8.6..10), facing the wall
    policy = random_policy()
    steps = {}
    for wander in (False, True):
        record = new_record(1, 50)
        ep = EvalParams(wander, 50, 1.0 / 3.0, 4.0)
        evaluation_episodes(arrays, params, repr_params(TrainConfig()), True, ep,
                            np.random.default_rng(0), make_buffers(arrays, params),
                            policy.table, start, record)
        steps[wander] = (int(record.steps[0]), int(record.status[0]))
    assert steps[False] == (1, GOAL)
    assert steps[True][0] > 1
    assert steps[True][1] in (COLLISION, TIMEOUT)


# --- metrics --------------------------------------------------------------------------------


def test_trained_policy_beats_a_random_one(trained: Path) -> None:
    world = load_world("office")
    config = EvalConfig(mode="goal", seed=1)
    learned = evaluate(load_any_policy(trained), world, SIM, config).summary()
    chance = evaluate(random_policy(), world, SIM, config).summary()
    assert chance["success_rate"] <= 0.1
    assert learned["success_rate"] >= chance["success_rate"] + 0.3
    for summary in (learned, chance):
        total = summary["success_rate"] + summary["collision_rate"] + summary["timeout_rate"]
        assert total == pytest.approx(1.0)


def test_wander_metrics_are_sane(transferred: Path) -> None:
    world = load_world("floor")
    config = EvalConfig(mode="wander", runs=12, steps=400, seed=2)
    evaluation = evaluate(load_any_policy(transferred), world, SIM, config)
    rec, valid = evaluation.record, evaluation.valid()
    summary = evaluation.summary()
    assert set(rec.status.tolist()) <= {COLLISION, TIMEOUT}
    survived = rec.status == TIMEOUT
    assert survived.any()
    np.testing.assert_array_equal(rec.steps[survived], 400)
    assert (rec.steps[~survived] < 400).all()
    for kept in np.flatnonzero(survived):  # a run that never touched a wall kept its distance
        assert rec.clearance[kept, valid[kept]].min() > RADIUS
    assert summary["mean_distance"] > 0
    assert summary["mean_clearance"] > RADIUS
    assert summary["collision_rate"] == pytest.approx(1 - survived.mean())
    assert 0 <= summary["middle_band_share"] <= 1 and 0 < summary["corridor_share"] <= 1
    # the distance is the path length of the recorded poses (the colliding move excluded)
    for run in range(config.runs):
        poses = rec.poses[run, : rec.steps[run] + 1 - int(rec.status[run] == COLLISION)]
        length = np.hypot(*np.diff(poses[:, :2], axis=0).T).sum()
        assert rec.travelled[run, rec.steps[run]] == pytest.approx(length)


def test_same_seed_same_numbers(transferred: Path) -> None:
    world = load_world("office")
    policy = load_any_policy(transferred)
    sim = SimConfig(rho=10)
    runs = [evaluate(policy, world, sim, EvalConfig(mode="wander", runs=6, steps=300, seed=s))
            for s in (4, 4, 5)]
    assert json.dumps(runs[0].summary()) == json.dumps(runs[1].summary())
    np.testing.assert_array_equal(runs[0].record.poses, runs[1].record.poses)
    assert not np.array_equal(runs[0].record.poses, runs[2].record.poses)


@pytest.mark.parametrize("world_name", ["office-nolandmarks", "floor"])
@pytest.mark.parametrize("which", ["transferred", "ad-hoc grlpr"])
def test_any_policy_runs_in_unknown_worlds(
    world_name: str, which: str, trained: Path, transferred: Path
) -> None:
    policy = load_any_policy(transferred if which == "transferred" else trained)
    world = load_world(world_name)
    for mode in ("goal", "wander"):
        summary = evaluate(policy, world, SimConfig(rho=20),
                           EvalConfig(mode=mode, runs=4, steps=200, seed=0)).summary()
        numbers = [v for v in summary.values() if isinstance(v, float)]
        assert numbers and all(math.isfinite(v) for v in numbers)


# --- loading ------------------------------------------------------------------------------------


def test_load_any_policy_kinds(trained: Path, transferred: Path) -> None:
    grlpr = load_any_policy(trained)
    assert (grlpr.kind, grlpr.grlpr, grlpr.variant) == ("grlpr", True, "eq1")
    assert grlpr.table.num_rows > 1000
    only = load_any_policy(transferred)
    assert (only.kind, only.grlpr, only.variant, only.table.num_rows) == ("rlpr-only", False,
                                                                          "eq1", 0)
    assert only.table.init.shape == (2048, 3) and np.abs(only.table.init).max() > 0


def test_load_any_policy_errors(tmp_path: Path, trained: Path) -> None:
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file")
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, x=np.zeros(3))
    cases = {tmp_path / "missing.npz": "no such", garbage: "expected an npz policy file",
             foreign: "missing array"}
    for path, words in cases.items():
        with pytest.raises(ValueError, match=words) as info:
            load_any_policy(path)
        assert str(path) in str(info.value) and "\n" not in str(info.value)
    with np.load(trained) as data:
        arrays = dict(data)
    meta = json.loads(str(arrays["meta"]))
    arrays["meta"] = np.array(json.dumps({**meta, "variant": "split"}))
    wrong = tmp_path / "wrong-variant.npz"
    np.savez(wrong, **arrays)
    with pytest.raises(ValueError, match="expected 8192 rows for variant 'split'"):
        load_any_policy(wrong)


@pytest.mark.parametrize(("change", "field"), [
    ({"train_config": "oops"}, "train_config"),
    ({"train_config": {"sim": [1, 2]}}, "train_config.sim"),
    ({"near_depth": "deep"}, "near_depth"),
    ({"near_depth": -5}, "near_depth"),
    ({"num_rays": 10**9}, "num_rays"),
    ({"num_rays": "seven"}, "num_rays"),
    ({"grlpr": "yes"}, "grlpr"),
    ({"num_actions": 9}, "num_actions"),
])
@pytest.mark.parametrize("kind", ["learned", "rlpr-only"])
def test_a_hand_edited_meta_field_is_refused_naming_it(
        tmp_path: Path, trained: Path, transferred: Path, change: dict, field: str,
        kind: str) -> None:
    """They gave tracebacks (AttributeError, TypeError), a 60 GB allocation, or were taken
    as they were ("grlpr": "yes")."""
    with np.load(trained if kind == "learned" else transferred) as data:
        arrays = dict(data)
    meta = json.loads(str(arrays["meta"]))
    arrays["meta"] = np.array(json.dumps({**meta, **change}))
    edited = tmp_path / "edited.npz"
    np.savez(edited, **arrays)
    with pytest.raises(ValueError, match=rf"edited.npz: meta\.{field}: expected ") as info:
        load_any_policy_with_meta(edited)
    assert "\n" not in str(info.value)


# --- trajectories -------------------------------------------------------------------------------


def test_trajectories_json_and_pictures(tmp_path: Path, trained: Path) -> None:
    world = load_world("floor")
    evaluation = evaluate(load_any_policy(trained), world, SIM,
                          EvalConfig(mode="wander", runs=5, steps=300, seed=0))
    data = trajectories_data(evaluation, world, "trained")
    assert data["world"] == "floor" and data["mode"] == "wander" and len(data["runs"]) == 5
    for run, steps, status in zip(data["runs"], evaluation.record.steps,
                                  evaluation.status_names(), strict=True):
        assert len(run["poses"]) == steps + 1 and run["status"] == status
        assert all(len(p) == 3 for p in run["poses"])
    save_trajectories_json(tmp_path / "runs.json", evaluation, world, "trained")
    assert json.loads((tmp_path / "runs.json").read_text()) == data
    plot_trajectories(tmp_path / "runs.png", evaluation, world, "five runs")
    plot_trajectories(tmp_path / "runs.svg", evaluation, world)
    assert (tmp_path / "runs.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = (tmp_path / "runs.svg").read_text()
    assert "<svg" in svg and ("collision" in svg) == ("collision" in evaluation.status_names())
    assert not list(tmp_path.glob(".*.tmp"))
