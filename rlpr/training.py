"""The paper's training protocol (Section 4.1).

Training episodes start at random collision-free poses of the start regions. After every
``test_every`` (100) episodes a test block runs from the world's fixed test start poses,
greedy and without learning; it records success, collision and timeout rates and the mean
steps. Test blocks draw from their own Generator, so testing never changes the training run.
"""

from __future__ import annotations

import copy
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from rlpr.episodes import ReprParams, greedy_episodes, learn_episodes, new_stats
from rlpr.qlambda import LearnConfig, new_traces
from rlpr.qtable import QTable, ensure_room, new_table
from rlpr.regions import DEFAULT_NEAR_DEPTH, RegionConfig, Variant, num_bits
from rlpr.transfer import initial_q_from_transfer
from sim.arrays import world_arrays
from sim.config import COLLISION, GOAL, TIMEOUT, SimConfig
from sim.kernels.robot import random_start
from sim.kernels.sensing import SensorBuffers, make_buffers
from sim.world import World


class TrainConfig(BaseModel):
    """One training run."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    episodes: int = Field(40_000, ge=1, le=10_000_000, description="[paper] Training episodes.")
    test_every: int = Field(100, ge=1, description="[paper] Training episodes between test blocks.")
    seed: int = Field(0, ge=0, description="Seed of every Generator of the run.")
    variant: Variant = Field("eq1", description="[paper] RLPR variant: Eq. (1) or the split regions of Fig. 2(c).")
    near_depth: float = Field(DEFAULT_NEAR_DEPTH, gt=0, le=5, description="[choice; range 0.25-0.75 m; calibrated 0.7, first guess 0.5] Depth of the near regions R9..R13 beyond the robot's box, m.")
    sim: SimConfig = Field(default_factory=SimConfig)
    learn: LearnConfig = Field(default_factory=LearnConfig)


@dataclass
class TestBlock:
    """One row of the learning curve."""

    episode: int  # training episodes done before this test block
    success_rate: float
    collision_rate: float
    timeout_rate: float
    mean_steps: float
    train_success_rate: float  # over the training episodes since the last block
    observations: int  # rows of the Q table
    seconds: float  # wall time since the start of training


@dataclass
class TrainState:
    """Everything a run carries between blocks; the web app drives one of these too."""

    config: TrainConfig
    world: World
    table: QTable
    rng: np.random.Generator
    test_rng: np.random.Generator
    episodes_done: int = 0
    steps_done: int = 0
    curve: list[TestBlock] = field(default_factory=list)
    seconds: float = 0.0


def initialise_from_transfer(state: TrainState, q_prime: np.ndarray, *, resumed: bool,
                             source: str = "the transferred policy") -> None:
    """Start unseen observations at Q'(o', a) (end of Section 5.2); ValueError if it does not fit.

    The start values are :func:`rlpr.transfer.initial_q_from_transfer` of every psi_r code.
    Tabular: a new row starts at them (``table.init``, by psi_r; not learned and not in
    checkpoints, so it is set again on resume). GRLPR: the coarse tiling starts at them once
    (Q = fine (0) + coarse); on resume it already holds learned values.
    """
    needed = state.table.init.shape
    if q_prime.shape != needed:
        raise ValueError(f"{source}: a policy for {q_prime.shape[0]} psi_r codes and "
                         f"{q_prime.shape[1]} actions; this run needs {needed[0]} and "
                         f"{needed[1]} (check the RLPR variant)")
    start = initial_q_from_transfer(np.arange(needed[0]), q_prime)
    if state.config.learn.grlpr:
        if not resumed:
            state.table.coarse[:] = start
    else:
        state.table.init[:] = start


def repr_params(config: TrainConfig) -> ReprParams:
    regions = RegionConfig(box_half_size=config.sim.robot_radius, near_depth=config.near_depth,
                           outer_extent=config.sim.line_range)
    return ReprParams(config.variant == "split", regions.box_half_size, regions.near_depth)


TEST_START_CLEARANCE = 0.5
"""[choice] Generated test starts (for a world without any) keep this far from the walls, m,
like the shipped worlds' fixed test starts."""

ROWS_PER_CALL = 2_000_000
"""Table rows one compiled call may add at most (sizes the growth before the call)."""


def test_starts(world: World, seed: int, count: int = 24,
                start_clearance: float | None = None) -> np.ndarray:
    """The world's fixed test poses, or ``count`` seeded random starts if it has none:
    :data:`TEST_START_CLEARANCE` from every wall, or, where a world has no room for that (a
    corridor 1 m wide), ``start_clearance`` (the episodes' own, robot_radius +
    start_clearance), else ValueError. (Each pose left where no start was found used to stay
    at (0, 0, 0), a wall's corner: every test collided at once, 0 % success, and no word.)"""
    arrays = world_arrays(world)
    if arrays.test_starts.shape[0]:
        return arrays.test_starts
    clearances = [TEST_START_CLEARANCE]
    if start_clearance is not None and start_clearance < TEST_START_CLEARANCE:
        clearances.append(start_clearance)
    for clearance in clearances:
        rng = np.random.default_rng([seed, 2])
        poses = np.zeros((count, 3))
        if all(random_start(rng, arrays.walls, arrays.start_vertices, arrays.start_offsets,
                            arrays.start_cdf, clearance, poses[i]) for i in range(count)):
            return poses
    raise ValueError(
        f"world {world.name!r} has no test starts and its start regions no room for random "
        f"ones {clearances[-1]:g} m from every wall: widen them, or give it test_starts")


def new_state(config: TrainConfig, world: World, table: QTable | None = None) -> TrainState:
    if table is None:
        table = new_table(config.sim.num_rays + 1, config.sim.num_actions,
                          1 << num_bits(config.variant))
    return TrainState(config, world, table, np.random.default_rng(config.seed),
                      np.random.default_rng([config.seed, 1]))


class _Runner:
    """The compiled pieces bound to one world and config (built once per run)."""

    def __init__(self, state: TrainState) -> None:
        c = state.config
        self.arrays = world_arrays(state.world)
        self.params = c.sim.kernel_params()
        self.rp = repr_params(c)
        self.lp = c.learn.kernel_params()
        self.buf = make_buffers(self.arrays, self.params)
        self.traces = new_traces(c.learn.max_traces)
        self.tests = test_starts(state.world, c.seed,
                                 start_clearance=c.sim.robot_radius + c.sim.start_clearance)
        self.no_starts = np.zeros((0, 3))

    def learn(self, state: TrainState, episodes: int) -> np.ndarray:
        """Train ``episodes`` episodes; returns their final statuses."""
        per_episode = self.params.step_limit + 1  # rows one episode can add at most
        per_call = max(1, min(episodes, ROWS_PER_CALL // per_episode))
        status = np.zeros(episodes, np.int64)
        for first in range(0, episodes, per_call):
            stats = new_stats(min(per_call, episodes - first))
            # room for every observation this call could possibly add, so it never fills
            state.table = ensure_room(state.table, stats.status.shape[0] * per_episode)
            state.steps_done += learn_episodes(self.arrays, self.params, self.rp, self.lp,
                                               state.rng, self.buf, state.table, self.traces,
                                               self.no_starts, stats)
            status[first:first + stats.status.shape[0]] = stats.status
        return status

    def test(self, state: TrainState, table: QTable | None = None,
             buf: SensorBuffers | None = None) -> tuple[np.ndarray, np.ndarray]:
        """A test block on ``table`` (default the state's), with ``buf`` (default the learning's
        sensor buffers; a block run beside the learning needs its own)."""
        stats = new_stats(self.tests.shape[0])
        greedy_episodes(self.arrays, self.params, self.rp, state.config.learn.grlpr,
                        state.test_rng, self.buf if buf is None else buf,
                        state.table if table is None else table, self.tests, stats)
        return stats.status, stats.steps


def _test_block(state: TrainState, train_status: np.ndarray, status: np.ndarray,
                steps: np.ndarray, start: float) -> TestBlock:
    return TestBlock(
        episode=state.episodes_done,
        success_rate=float(np.mean(status == GOAL)),
        collision_rate=float(np.mean(status == COLLISION)),
        timeout_rate=float(np.mean(status == TIMEOUT)),
        mean_steps=float(np.mean(steps)),
        train_success_rate=float(np.mean(train_status == GOAL)),
        observations=state.table.num_rows,
        seconds=time.perf_counter() - start,
    )


def table_copy(table: QTable) -> QTable:
    """A copy of the rows in use (no spare room): what a test block run beside the learning
    reads while the learning goes on changing the table."""
    n = table.num_rows
    return QTable(table.slots.copy(), table.keys[:n].copy(), table.values[:n].copy(),
                  table.coarse.copy(), table.init.copy(), table.filled.copy())


def spare_core() -> bool:
    """Whether this process may use a second core (:func:`run_training`'s ``tests_beside``
    for a run that is alone: ``rlpr-lab train``, the web app's background training)."""
    try:
        return len(os.sched_getaffinity(0)) > 1
    except AttributeError:  # not on Linux
        return (os.cpu_count() or 1) > 1


def run_training(
    state: TrainState, episodes: int | None = None,
    on_block: Callable[[TrainState, TestBlock], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    *, tests_beside: bool = False,
) -> TrainState:
    """Train ``episodes`` more episodes (default: up to ``config.episodes``) with test blocks.

    ``tests_beside``: run each test block in a second thread, on a copy of the table as the
    block found it, while the next training episodes run (both release the GIL): one run on
    two cores. The results are the same to the bit (the tests read a copy and draw from
    their own Generator; :func:`_run_beside`); only ``TestBlock.seconds`` differs. Off for
    work that already fills every core (a sweep's jobs)."""
    c = state.config
    target = c.episodes if episodes is None else state.episodes_done + episodes
    runner = _Runner(state)
    start = time.perf_counter() - state.seconds
    if tests_beside:
        return _run_beside(state, runner, target, start, on_block, should_stop)
    while state.episodes_done < target:
        if should_stop is not None and should_stop():
            break
        n = min(c.test_every, target - state.episodes_done)
        train_status = runner.learn(state, n)
        state.episodes_done += n
        status, steps = runner.test(state)
        block = _test_block(state, train_status, status, steps, start)
        state.seconds = block.seconds
        state.curve.append(block)
        if on_block is not None:
            on_block(state, block)
    return state


def _run_beside(state: TrainState, runner: _Runner, target: int, start: float,
                on_block: Callable[[TrainState, TestBlock], None] | None,
                should_stop: Callable[[], bool] | None) -> TrainState:
    """:func:`run_training` with each test block in a second thread beside the next block's
    training. ``on_block`` sees the state as the block ended (a copy of the table and the
    training Generator then; the test Generator, the counts and the curve as they were), so
    a checkpoint written there is the one the one-thread loop writes. It is called once the
    test is done, so it runs one block's training late, and ``should_stop`` is asked before
    each block's training, with the block before still being tested."""
    from concurrent.futures import Future, ThreadPoolExecutor

    c = state.config
    test_buf = make_buffers(runner.arrays, runner.params)
    pending: tuple[Future[tuple[np.ndarray, np.ndarray]], TrainState, np.ndarray] | None = None

    def finish() -> None:
        nonlocal pending
        if pending is None:
            return
        future, at_end, train_status = pending
        pending = None
        status, steps = future.result()
        block = _test_block(at_end, train_status, status, steps, start)
        at_end.seconds = state.seconds = block.seconds
        state.curve.append(block)
        if on_block is not None:
            on_block(at_end, block)

    with ThreadPoolExecutor(1, thread_name_prefix="rlpr-test-block") as tester:
        try:
            while state.episodes_done < target:
                if should_stop is not None and should_stop():
                    break
                n = min(c.test_every, target - state.episodes_done)
                train_status = runner.learn(state, n)
                finish()  # the block before: its test ran beside this training
                state.episodes_done += n
                at_end = replace(state, table=table_copy(state.table),
                                 rng=copy.deepcopy(state.rng))
                pending = (tester.submit(runner.test, at_end, at_end.table, test_buf),
                           at_end, train_status)
            finish()
        finally:
            if pending is not None:  # an error: let the thread end before the pool does
                pending[0].cancel()
                pending[0].exception()
    return state


def summary(state: TrainState, last_blocks: int = 10) -> dict[str, Any]:
    """The headline numbers: means over the last ``last_blocks`` test blocks."""
    tail = state.curve[-last_blocks:]
    return {
        "final_success_rate": float(np.mean([b.success_rate for b in tail])) if tail else 0.0,
        "final_collision_rate": float(np.mean([b.collision_rate for b in tail])) if tail else 0.0,
        "final_timeout_rate": float(np.mean([b.timeout_rate for b in tail])) if tail else 0.0,
        "episodes": state.episodes_done,
        "steps": state.steps_done,
        "observations": state.table.num_rows,
        "seconds": round(state.seconds, 3),
        "steps_per_s": round(state.steps_done / state.seconds, 1) if state.seconds else 0.0,
    }


def curve_rows(state: TrainState) -> list[dict[str, Any]]:
    return [asdict(b) for b in state.curve]
