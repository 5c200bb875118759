"""The compiled learner against its plain-Python twin, step for step (CleanRL-style check).

Both run from the same seed on the office world: the same episodes (status, steps, return),
the same visited observations, the same Q-values (within 1e-12) and the Generator left in
the same state (so the random draws came in the same order).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest

from rlpr.episodes import greedy_episodes, learn_episodes, new_stats
from rlpr.qlambda import LearnConfig, new_traces
from rlpr.qtable import QTable, new_table
from rlpr.reference import (
    ReferenceTable,
    greedy_action,
    reference_greedy,
    reference_learn,
)
from rlpr.regions import num_bits
from rlpr.training import TrainConfig, repr_params
from sim.arrays import WorldArrays, world_arrays
from sim.config import COLLISION, GOAL, TIMEOUT, SimConfig
from sim.kernels.sensing import make_buffers
from sim.loading import load_world

EPISODES = 40
NO_STARTS = np.zeros((0, 3))


@cache
def _office() -> WorldArrays:
    return world_arrays(load_world("office"))


@dataclass
class Setup:
    config: TrainConfig
    table: QTable  # the compiled learner's table, possibly pre-trained

    @property
    def num_codes(self) -> int:
        return 1 << num_bits(self.config.variant)


def _setup(config: TrainConfig, pretrain: int = 0, init_seed: int | None = None) -> Setup:
    """A table for ``config``, optionally transfer-initialised and trained ``pretrain`` episodes."""
    c = config
    table = new_table(c.sim.num_rays + 1, c.sim.num_actions, 1 << num_bits(c.variant), 1 << 16)
    if init_seed is not None:
        table.init[:] = np.random.default_rng(init_seed).uniform(-0.5, 0.5, table.init.shape)
    if pretrain:
        _fast_learn(config, table, np.random.default_rng(12345), pretrain)
    return Setup(config, table)


def _fast_learn(config: TrainConfig, table: QTable, rng: np.random.Generator,
                episodes: int) -> np.ndarray:
    arrays, params = _office(), config.sim.kernel_params()
    stats = new_stats(episodes)
    steps = learn_episodes(arrays, params, repr_params(config), config.learn.kernel_params(),
                           rng, make_buffers(arrays, params), table,
                           new_traces(config.learn.max_traces), NO_STARTS, stats)
    assert steps > 0, "the table filled up"
    return np.stack([stats.status, stats.steps, stats.reward])


def _reference_learn(config: TrainConfig, ref: ReferenceTable, rng: np.random.Generator,
                     episodes: int) -> np.ndarray:
    arrays, params = _office(), config.sim.kernel_params()
    results = reference_learn(arrays, params, repr_params(config), config.learn.kernel_params(),
                              rng, make_buffers(arrays, params), ref, episodes,
                              config.learn.max_traces)
    return np.array([[r.status for r in results], [r.steps for r in results],
                     [r.reward for r in results]], dtype=np.float64)


def _assert_same_table(table: QTable, ref: ReferenceTable, num_codes: int) -> None:
    n = table.num_rows
    keys = [tuple(int(v) for v in table.keys[row]) for row in range(n)]
    assert len(set(keys)) == n, "the compiled table holds an observation twice"
    assert set(keys) == set(ref.fine), "different visited observations"
    assert keys == list(ref.fine), "observations first seen in a different order"
    fine = np.array([ref.fine[k] for k in keys]).reshape(n, -1)
    np.testing.assert_allclose(table.values[:n], fine, rtol=0, atol=1e-12)
    coarse = np.zeros_like(table.coarse)
    for code, values in ref.coarse.items():
        coarse[code] = values
    assert coarse.shape[0] == num_codes
    np.testing.assert_allclose(table.coarse, coarse, rtol=0, atol=1e-12)


def _compare(setup: Setup, seed: int = 7, episodes: int = EPISODES) -> np.ndarray:
    config, table = setup.config, setup.table
    ref = ReferenceTable.from_qtable(table, config.learn.grlpr)
    fast_rng, ref_rng = np.random.default_rng(seed), np.random.default_rng(seed)
    fast = _fast_learn(config, table, fast_rng, episodes)
    slow = _reference_learn(config, ref, ref_rng, episodes)
    np.testing.assert_array_equal(fast[0], slow[0], err_msg="episode statuses differ")
    np.testing.assert_array_equal(fast[1], slow[1], err_msg="episode lengths differ")
    np.testing.assert_allclose(fast[2], slow[2], rtol=0, atol=1e-12)
    assert fast_rng.bit_generator.state == ref_rng.bit_generator.state, "random draws differ"
    _assert_same_table(table, ref, setup.num_codes)
    return fast


def _config(grlpr: bool, accumulating: bool, variant: str, **sim: object) -> TrainConfig:
    return TrainConfig.model_validate({
        "variant": variant, "sim": SimConfig.model_validate(sim),
        "learn": LearnConfig(grlpr=grlpr, accumulating=accumulating),
    })


@pytest.mark.parametrize("variant", ["eq1", "split"])
@pytest.mark.parametrize("accumulating", [False, True], ids=["replacing", "accumulating"])
@pytest.mark.parametrize("grlpr", [False, True], ids=["tabular", "grlpr"])
def test_learner_matches_reference_after_pretraining(grlpr: bool, accumulating: bool,
                                                     variant: str) -> None:
    """From a table trained 300 episodes: goals, collisions, ties and trace cuts all occur."""
    fast = _compare(_setup(_config(grlpr, accumulating, variant), pretrain=300))
    assert fast[1].sum() > 500  # enough steps to have decayed and cut traces many times
    assert np.any(fast[0] == COLLISION)


@pytest.mark.parametrize("grlpr", [False, True], ids=["tabular", "grlpr"])
def test_learner_matches_reference_from_scratch(grlpr: bool) -> None:
    _compare(_setup(_config(grlpr, False, "eq1")))


def test_learner_matches_reference_with_noise_and_full_traces() -> None:
    """rho holes drawn per episode, sigma < 1, and a trace list small enough to overflow."""
    config = _config(True, True, "eq1", rho=10, sigma=0.8, noise_redraw="episode",
                     prolongation=0.05)
    config = config.model_copy(update={"learn": config.learn.model_copy(
        update={"max_traces": 8})})
    _compare(_setup(config, pretrain=100))


def test_learner_matches_reference_with_each_tiling_stepping_by_alpha() -> None:
    """GRLPR with grlpr_step 'each', merged lines and separate per-line holes."""
    config = _config(True, False, "split", rho=10, merge_collinear=True, hole_count="per-line",
                     hole_placement="separate")
    config = config.model_copy(update={"learn": config.learn.model_copy(
        update={"grlpr_step": "each"})})
    _compare(_setup(config, pretrain=100))


def test_learner_matches_reference_with_timeouts() -> None:
    """A short step limit: truncated episodes bootstrap from the last observation."""
    fast = _compare(_setup(_config(True, False, "eq1", step_limit=25), pretrain=50))
    assert np.any(fast[0] == TIMEOUT)


def test_learner_matches_reference_with_transferred_init() -> None:
    """New rows start at init[psi_r] (transfer-initialised learning), not at zero."""
    _compare(_setup(_config(False, False, "split", rho=3), init_seed=3))


@pytest.mark.parametrize("grlpr", [False, True], ids=["tabular", "grlpr"])
def test_greedy_test_runs_match_reference(grlpr: bool) -> None:
    config = _config(grlpr, False, "eq1", sigma=0.9)
    setup = _setup(config, pretrain=400, init_seed=5 if not grlpr else None)
    table, arrays, params = setup.table, _office(), config.sim.kernel_params()
    ref = ReferenceTable.from_qtable(table, grlpr)
    starts = arrays.test_starts
    before = table.values.copy(), table.coarse.copy(), table.num_rows
    stats = new_stats(starts.shape[0])
    fast_rng, ref_rng = np.random.default_rng(3), np.random.default_rng(3)
    greedy_episodes(arrays, params, repr_params(config), grlpr, fast_rng,
                    make_buffers(arrays, params), table, starts, stats)
    results = reference_greedy(arrays, params, repr_params(config), ref_rng,
                               make_buffers(arrays, params), ref, starts)
    assert stats.status.tolist() == [r.status for r in results]
    assert stats.steps.tolist() == [r.steps for r in results]
    assert fast_rng.bit_generator.state == ref_rng.bit_generator.state
    assert np.any(stats.status == GOAL) or np.any(stats.status == COLLISION)
    np.testing.assert_array_equal(table.values, before[0])  # test runs do not learn
    np.testing.assert_array_equal(table.coarse, before[1])
    assert table.num_rows == before[2]


def test_greedy_action_breaks_ties_with_one_draw() -> None:
    rng = np.random.default_rng(0)
    assert greedy_action([0.0, 1.0, 0.5], rng) == 1
    assert rng.bit_generator.state == np.random.default_rng(0).bit_generator.state
    picks = {greedy_action([1.0, 0.0, 1.0], rng) for _ in range(50)}
    assert picks == {0, 2}


def test_grlpr_step_sets_each_tilings_share_of_alpha() -> None:
    assert LearnConfig(grlpr=True).kernel_params().tiling_share == 0.5
    assert LearnConfig(grlpr=True, grlpr_step="each").kernel_params().tiling_share == 1.0
    assert LearnConfig(grlpr=False, grlpr_step="split").kernel_params().tiling_share == 1.0
