"""Golden tables: a few seeded trainings must leave bit for bit the tables they left when
these hashes were taken (issue 31: a faster engine keeps its results where its arithmetic and
random draws are unchanged). A change that alters them on purpose says why in its commit and
takes new hashes (``python -m tests.rlpr.test_golden``)."""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import replace
from typing import Any

import pytest

from rlpr import training
from rlpr.qtable import QTable
from rlpr.readings import get_reading
from rlpr.training import TrainConfig, TrainState, new_state, run_training
from sim.loading import load_world

GOLDEN = {  # (world, rho, grlpr, seed): sha256 of keys, values and coarse, first 16 digits
    ("office", None, True, 0): "d082183418deea66",
    ("office", 20, True, 1): "7aa62d605e931cac",
    ("loop", None, False, 0): "3c70ed4e1e4fdc70",
    ("loop", 20, False, 1): "c7b9a6e7891dee49",
}
EPISODES = 400


def _hash(table: QTable) -> str:
    n = table.num_rows
    data = table.keys[:n].tobytes() + table.values[:n].tobytes() + table.coarse.tobytes()
    return hashlib.sha256(data).hexdigest()[:16]


def _state(world: str, rho: int | None, grlpr: bool, seed: int) -> TrainState:
    reading = get_reading("calibrated")
    config = TrainConfig(episodes=EPISODES, test_every=100, seed=seed, sim=reading.sim(rho=rho),
                         learn=reading.learn().model_copy(update={"grlpr": grlpr}))
    return new_state(config, load_world(world))


def table_hash(world: str, rho: int | None, grlpr: bool, seed: int) -> str:
    state = _state(world, rho, grlpr, seed)
    run_training(state)
    return _hash(state.table)


@pytest.mark.parametrize("case", list(GOLDEN), ids=lambda c: "-".join(map(str, c)))
def test_a_seeded_training_leaves_its_golden_table(case: tuple[str, int | None, bool, int]
                                                   ) -> None:
    assert table_hash(*case) == GOLDEN[case]


@pytest.mark.parametrize("case", [("office", 20, True, 1), ("loop", None, False, 0)],
                         ids=lambda c: "-".join(map(str, c)))
def test_test_blocks_beside_the_training_change_nothing_but_the_clock(
        case: tuple[str, int | None, bool, int]) -> None:
    """The golden table, the same curve, and every on_block sees the state the one-thread
    loop shows it: episodes, steps, the table and both Generators as the block ended."""
    def run(beside: bool) -> tuple[TrainState, list[tuple[Any, ...]]]:
        seen: list[tuple[Any, ...]] = []

        def on_block(state: TrainState, block: training.TestBlock) -> None:
            seen.append((block.episode, state.episodes_done, state.steps_done, len(state.curve),
                         state.curve[-1] is block, _hash(state.table), state.table.num_rows,
                         json.dumps(state.rng.bit_generator.state),
                         json.dumps(state.test_rng.bit_generator.state)))

        state = _state(*case)
        run_training(state, on_block=on_block, tests_beside=beside)
        return state, seen

    alone, seen_alone = run(False)
    beside, seen_beside = run(True)
    assert _hash(beside.table) == GOLDEN[case]
    assert seen_beside == seen_alone and len(seen_alone) == EPISODES // 100
    assert [replace(b, seconds=0.0) for b in beside.curve] == [
        replace(b, seconds=0.0) for b in alone.curve]
    assert (beside.episodes_done, beside.steps_done) == (alone.episodes_done, alone.steps_done)
    assert beside.rng.bit_generator.state == alone.rng.bit_generator.state
    assert beside.test_rng.bit_generator.state == alone.test_rng.bit_generator.state


def test_beside_a_stop_ends_after_the_block_in_test_and_an_error_reaches_the_caller() -> None:
    blocks: list[int] = []
    state = _state("office", None, True, 0)
    run_training(state, on_block=lambda _, b: blocks.append(b.episode),
                 should_stop=lambda: len(blocks) >= 1, tests_beside=True)
    # asked before the third block's training: the first block was done, the second in test
    assert blocks == [100, 200] and state.episodes_done == 200

    def fail(_: TrainState, block: training.TestBlock) -> None:
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        run_training(_state("office", None, True, 0), on_block=fail, tests_beside=True)


if __name__ == "__main__":  # print the hashes of this code, to paste above
    for key in GOLDEN:
        print(f"    {key!r}: {table_hash(*key)!r},", file=sys.stdout)
