"""The training protocol (rlpr/training.py, rlpr/runs.py): test blocks, determinism, resuming,
checkpoints and policy files, and that it learns."""

from __future__ import annotations

import json
import re
from dataclasses import asdict
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rlpr import runs
from rlpr.policy import load_policy, policy_bytes, save_policy
from rlpr.qlambda import LearnConfig
from rlpr.reference import ReferenceTable, reference_greedy
from rlpr.training import TestBlock as Block
from rlpr.training import (
    TrainConfig,
    TrainState,
    new_state,
    repr_params,
    run_training,
    summary,
)
from sim.arrays import world_arrays
from sim.config import GOAL, SimConfig
from sim.kernels.sensing import make_buffers
from sim.loading import load_world
from sim.world import World


@cache
def _office() -> World:
    return load_world("office")


def _config(episodes: int = 300, seed: int = 0, grlpr: bool = True, **sim: Any) -> TrainConfig:
    return TrainConfig(episodes=episodes, seed=seed, sim=SimConfig.model_validate(sim),
                       learn=LearnConfig(grlpr=grlpr))


def _train(config: TrainConfig, **kwargs: Any) -> TrainState:
    return run_training(new_state(config, _office()), **kwargs)


def _curve(state: TrainState) -> list[dict[str, Any]]:
    """The learning curve without the wall times."""
    return [{k: v for k, v in asdict(b).items() if k != "seconds"} for b in state.curve]


def _assert_same_table(a: TrainState, b: TrainState) -> None:
    n = a.table.num_rows
    assert b.table.num_rows == n
    np.testing.assert_array_equal(a.table.keys[:n], b.table.keys[:n])
    np.testing.assert_array_equal(a.table.values[:n], b.table.values[:n])
    np.testing.assert_array_equal(a.table.coarse, b.table.coarse)


def test_a_test_block_follows_every_test_every_episodes() -> None:
    seen: list[Block] = []
    config = _config(episodes=250).model_copy(update={"test_every": 100})
    state = _train(config, on_block=lambda _state, block: seen.append(block))
    assert [b.episode for b in state.curve] == [100, 200, 250]  # the last block may be short
    assert seen == state.curve
    num_tests = _office().test_starts.__len__()
    assert num_tests >= 20
    for block in state.curve:
        rates = (block.success_rate, block.collision_rate, block.timeout_rate)
        assert sum(rates) == pytest.approx(1.0)
        assert all(round(r * num_tests, 9).is_integer() for r in rates)
    assert state.curve[-1].observations == state.table.num_rows
    assert state.episodes_done == 250 and state.steps_done > 250


def test_a_test_block_is_greedy_from_the_world_test_starts_and_does_not_learn() -> None:
    """A block equals greedy runs of the plain twin from the world's test poses, on the table
    as it is after the training episodes; the block leaves that table as it was."""
    config = _config(episodes=200, sigma=0.9)
    state = run_training(new_state(config, _office()), episodes=100)
    test_rng_before = state.test_rng.bit_generator.state
    blocks: list[Block] = []
    tables: list[tuple[np.ndarray, np.ndarray, int]] = []

    def snapshot(state: TrainState, block: Block) -> None:
        blocks.append(block)
        t = state.table
        tables.append((t.values.copy(), t.coarse.copy(), t.num_rows))

    from rlpr.training import _Runner

    run_training(state, episodes=100, on_block=snapshot)
    values, coarse, rows = tables[0]
    _Runner(state).test(state)  # one more block on the same table: nothing learned
    np.testing.assert_array_equal(state.table.values, values)
    np.testing.assert_array_equal(state.table.coarse, coarse)
    assert state.table.num_rows == rows

    arrays, params = world_arrays(_office()), config.sim.kernel_params()
    rng = np.random.default_rng()
    rng.bit_generator.state = test_rng_before
    results = reference_greedy(arrays, params, repr_params(config), rng,
                               make_buffers(arrays, params),
                               ReferenceTable.from_qtable(state.table, grlpr=True),
                               arrays.test_starts)
    assert len(results) == len(_office().test_starts)
    assert blocks[0].success_rate == np.mean([r.status == GOAL for r in results])
    assert blocks[0].mean_steps == np.mean([r.steps for r in results])


def test_same_seed_gives_identical_curves_and_table() -> None:
    config = _config(episodes=300, rho=5, sigma=0.9)
    a, b = _train(config), _train(config)
    assert _curve(a) == _curve(b)
    _assert_same_table(a, b)
    assert a.steps_done == b.steps_done


def test_different_seeds_differ() -> None:
    a, b = _train(_config(seed=1)), _train(_config(seed=2))
    assert a.steps_done != b.steps_done
    assert _curve(a) != _curve(b)


def test_q_values_stay_finite() -> None:
    for grlpr in (False, True):
        state = _train(_config(episodes=500, grlpr=grlpr, rho=10))
        n = state.table.num_rows
        assert n > 100
        assert np.isfinite(state.table.values[:n]).all()
        assert np.isfinite(state.table.coarse).all()
        assert np.abs(state.table.values[:n]).max() <= 2.0  # |r| <= 1, the step below 1
        assert np.abs(state.table.values[:n]).max() > 0.0


def test_testing_does_not_change_the_training_run() -> None:
    """Test blocks draw from their own Generator: testing every 50 or 100 episodes leaves the
    learned table bit for bit the same (the test results themselves are new noisy runs)."""
    every_100 = _train(_config(episodes=400, rho=3).model_copy(update={"test_every": 100}))
    every_50 = _train(_config(episodes=400, rho=3).model_copy(update={"test_every": 50}))
    _assert_same_table(every_100, every_50)
    assert every_100.steps_done == every_50.steps_done
    assert every_100.rng.bit_generator.state == every_50.rng.bit_generator.state
    assert len(every_50.curve) == 2 * len(every_100.curve)


@pytest.mark.parametrize("grlpr", [False, True], ids=["tabular", "grlpr"])
def test_resuming_from_a_checkpoint_equals_an_uninterrupted_run(tmp_path: Path,
                                                                grlpr: bool) -> None:
    config = _config(episodes=500, grlpr=grlpr, rho=4, sigma=0.9)
    whole = _train(config)

    def checkpoint_at_200(state: TrainState, block: Block) -> None:
        if block.episode == 200:
            runs.save_checkpoint(tmp_path, state)

    partial = _train(config.model_copy(update={"episodes": 300}), on_block=checkpoint_at_200)
    runs.write_curves(tmp_path, partial)  # the curves go on past the checkpoint
    checkpoint = runs.latest_checkpoint(tmp_path)
    assert checkpoint is not None and checkpoint.name == "policy-0000200.npz"
    resumed = runs.restore_state(new_state(config, _office()), checkpoint,
                                 tmp_path / "curves.csv")
    assert resumed.episodes_done == 200 and len(resumed.curve) == 2
    run_training(resumed)
    _assert_same_table(whole, resumed)
    assert _curve(whole) == _curve(resumed)
    assert whole.steps_done == resumed.steps_done


def test_a_run_stopped_while_checkpointing_resumes_with_every_block(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Stopped between the checkpoint's two writes, a run resumes from the checkpoint before
    with every test block it had: its curve is the uninterrupted run's."""
    config = _config(episodes=400, rho=4)
    whole = _train(config)

    class Stopped(Exception):
        pass

    writes: list[str] = []

    def second_write_stops(write: Any) -> Any:
        def wrapped(*args: Any) -> None:
            writes.append(write.__name__)
            if len(writes) == 2:
                raise Stopped
            write(*args)
        return wrapped

    def checkpoint_every_100(state: TrainState, block: Block) -> None:
        if block.episode == 300:  # the second of this checkpoint's two writes never happens
            monkeypatch.setattr(runs, "save_policy", second_write_stops(runs.save_policy))
            monkeypatch.setattr(runs, "write_curves", second_write_stops(runs.write_curves))
        runs.save_checkpoint(tmp_path, state)

    with pytest.raises(Stopped):
        _train(config, on_block=checkpoint_every_100)
    monkeypatch.undo()
    checkpoint = runs.latest_checkpoint(tmp_path)
    assert checkpoint is not None and checkpoint.name == "policy-0000200.npz"
    resumed = runs.restore_state(new_state(config, _office()), checkpoint,
                                 tmp_path / "curves.csv")
    run_training(resumed)
    assert _curve(whole) == _curve(resumed)


def test_restore_refuses_curves_with_blocks_missing(tmp_path: Path) -> None:
    """A curve that lacks blocks before the checkpoint (written by a run stopped before the
    fix above) is refused, naming the blocks, instead of giving a curve with a gap."""
    state = _train(_config(episodes=300))
    path = runs.save_checkpoint(tmp_path, state)
    del state.curve[1:]
    runs.write_curves(tmp_path, state)
    with pytest.raises(ValueError, match=r"no test blocks for episodes 200-300, before the "
                                         r"checkpoint at 300.*delete policy-0000300\.npz"):
        runs.restore_state(new_state(_config(episodes=300), _office()), path,
                           tmp_path / "curves.csv")


def test_restore_refuses_another_configuration(tmp_path: Path) -> None:
    state = _train(_config(episodes=100))
    path = runs.save_checkpoint(tmp_path, state)
    with pytest.raises(ValueError, match="another configuration") as refused:
        runs.restore_state(new_state(_config(episodes=100, seed=5), _office()), path, None)
    # it names the setting that differs, with both values, and nothing else
    assert "(seed: 0 in the checkpoint, 5 now)" in str(refused.value)
    with pytest.raises(ValueError, match=r"\(sim\.sigma: 1\.0 in the checkpoint, 0\.8 now\)"):
        runs.restore_state(new_state(_config(episodes=100, sigma=0.8), _office()), path, None)


def test_policy_file_round_trip_without_pickle(tmp_path: Path) -> None:
    state = _train(_config(episodes=200))
    meta = runs.policy_meta(state)
    path = tmp_path / "policy.npz"
    save_policy(path, state.table, meta)
    with np.load(path, allow_pickle=False) as data:  # every array loads without pickle
        arrays = {k: data[k] for k in data.files}
    assert all(a.dtype != object for a in arrays.values())
    assert str(arrays["format"]) == "rlpr-lab-policy/1"
    assert json.loads(str(arrays["meta"]))["episodes"] == 200
    n = state.table.num_rows
    assert arrays["obs_landmarks"].shape == (n, 7) and arrays["obs_landmarks"].dtype == np.int32
    assert arrays["obs_rlpr"].shape == (n,) and arrays["q"].shape == (n, 3)
    policy = load_policy(path)
    assert policy.meta == json.loads(json.dumps(meta))
    assert policy.grlpr and policy.variant == "eq1"
    _assert_same_table(state, TrainState(state.config, state.world, policy.table,
                                         state.rng, state.test_rng))
    codes = state.table.keys[:n, -1]
    np.testing.assert_array_equal(policy.effective_q(),
                                  state.table.values[:n] + state.table.coarse[codes])
    assert policy_bytes(policy.table, policy.meta) == policy_bytes(state.table, meta)


@pytest.mark.parametrize("kind", ["text", "npy", "other_npz", "object_array", "empty"])
def test_files_that_are_not_policies_are_refused_naming_the_file(tmp_path: Path,
                                                                 kind: str) -> None:
    path = tmp_path / "policy.npz"
    if kind == "text":
        path.write_bytes(b"not a zip file")
    elif kind == "npy":
        with open(path, "wb") as f:
            np.save(f, np.zeros(3))
    elif kind == "other_npz":
        np.savez(path, q=np.zeros((2, 3)))
    elif kind == "object_array":
        np.savez(path, format=np.array([{"a": 1}], dtype=object))
    else:
        path.write_bytes(b"")
    with pytest.raises(ValueError) as error:
        load_policy(path)
    assert str(error.value).startswith(str(path))
    assert "\n" not in str(error.value)


def test_a_missing_policy_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no such file"):
        load_policy(tmp_path / "missing.npz")


def _random_policy_success(config: TrainConfig, blocks: int) -> float:
    """Greedy test runs on a zero table = uniformly random actions (every choice is a tie)."""
    state = new_state(config, _office())
    from rlpr.training import _Runner

    runner = _Runner(state)
    return float(np.mean([np.mean(runner.test(state)[0] == GOAL) for _ in range(blocks)]))


@pytest.mark.slow
def test_grlpr_learns_the_office_task_far_better_than_a_random_policy() -> None:
    """After 3000 episodes GRLPR (Eq. 1, perfect lines) reaches the goal from the test poses
    far more often than a random policy.

    Measured (seeds 0, 1, 2; mean of the last 10 test blocks of 32 runs): 0.42, 0.44, 0.65;
    the random policy: 0.007 (30 blocks, at most 1 goal in a block). The bar of 0.25 is 35
    times the random rate and 0.17 below the worst seed.
    """
    config = _config(episodes=3000, grlpr=True)
    random_rate = _random_policy_success(config, blocks=10)
    assert random_rate <= 0.05
    result = summary(_train(config))
    assert result["final_success_rate"] >= 0.25
    assert result["final_success_rate"] >= random_rate + 0.2
    assert result["episodes"] == 3000


def test_benchmark_labels_a_quick_measurement_as_extrapolated(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from bench import training as benchmark

    monkeypatch.setattr(benchmark, "QUICK_EPISODES", 200)
    monkeypatch.setattr(benchmark, "WARM_UP_EPISODES", 100)
    result = benchmark.measure_training(quick=True)
    assert "train_40k_seconds" not in result
    assert result["train_40k_seconds_extrapolated"] == pytest.approx(
        result["train_seconds_measured"] * 200, rel=0.01)
    assert result["train_episodes_measured"] == 200
    assert result["train_steps_per_s"] > 0 and result["test_steps"] > 0


@pytest.mark.parametrize(("row", "message"), [
    ("100,x,0.1,0.1,50,0.5,10,1.0", "line 2: success_rate is 'x', not a number"),
    ("100,7.5,0.1,0.1,50,0.5,10,1.0", "line 2: success_rate is 7.5, expected a rate from 0 to 1"),
    ("100,nan,0.1,0.1,50,0.5,10,1.0", "line 2: success_rate is nan, expected a finite number"),
])
def test_a_curves_file_edited_past_sense_says_where(tmp_path: Path, row: str,
                                                    message: str) -> None:
    """Read as it was, a hand-edited 7.5 became a 750 % success in a report."""
    path = tmp_path / "curves.csv"
    path.write_text(",".join(runs.CURVE_FIELDS) + "\n" + row + "\n")
    with pytest.raises(ValueError, match=re.escape(message)):
        runs.read_curves(path)
    path.write_text("episode,success_rate\n100,0.5\n")
    with pytest.raises(ValueError, match="it has no column 'collision_rate'"):
        runs.read_curves(path)
