"""Golden tables: a few seeded trainings must leave bit for bit the tables they left when
these hashes were taken (issue 31: a faster engine keeps its results where its arithmetic and
random draws are unchanged). A change that alters them on purpose says why in its commit and
takes new hashes (``python -m tests.rlpr.test_golden``)."""

from __future__ import annotations

import hashlib
import sys

import pytest

from rlpr.readings import get_reading
from rlpr.training import TrainConfig, new_state, run_training
from sim.loading import load_world

GOLDEN = {  # (world, rho, grlpr, seed): sha256 of keys, values and coarse, first 16 digits
    ("office", None, True, 0): "d082183418deea66",
    ("office", 20, True, 1): "7aa62d605e931cac",
    ("loop", None, False, 0): "3c70ed4e1e4fdc70",
    ("loop", 20, False, 1): "c7b9a6e7891dee49",
}
EPISODES = 400


def table_hash(world: str, rho: int | None, grlpr: bool, seed: int) -> str:
    reading = get_reading("calibrated")
    config = TrainConfig(episodes=EPISODES, test_every=100, seed=seed, sim=reading.sim(rho=rho),
                         learn=reading.learn().model_copy(update={"grlpr": grlpr}))
    state = new_state(config, load_world(world))
    run_training(state)
    table, n = state.table, state.table.num_rows
    data = table.keys[:n].tobytes() + table.values[:n].tobytes() + table.coarse.tobytes()
    return hashlib.sha256(data).hexdigest()[:16]


@pytest.mark.parametrize("case", list(GOLDEN), ids=lambda c: "-".join(map(str, c)))
def test_a_seeded_training_leaves_its_golden_table(case: tuple[str, int | None, bool, int]
                                                   ) -> None:
    assert table_hash(*case) == GOLDEN[case]


if __name__ == "__main__":  # print the hashes of this code, to paste above
    for key in GOLDEN:
        print(f"    {key!r}: {table_hash(*key)!r},", file=sys.stdout)
