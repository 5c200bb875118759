"""How fast the training protocol runs (``rlpr-lab bench``: ``train_steps_per_s``,
``train_40k_seconds``).

The run measured is the issue's headline configuration: office, GRLPR, Eq. (1), perfect
lines, sigma = 1, seed 0, a test block every 100 episodes. The clock covers the whole loop
(simulator, RLPR, learner and the test blocks) and nothing else: no file writing, no plotting,
and no compiling (a short warm-up run first loads or builds the numba cache).

It runs as ``rlpr-lab train`` does: with a second core, each test block in a second thread
beside the next block's training (``rlpr.training.run_training``'s ``tests_beside``, the same
results to the bit); ``train_40k_seconds_one_thread`` is the same run on one thread, measured
right after it, pinned to one core like the bench's other figures (not with ``--quick``).

``train_steps_per_s`` counts training steps only, over the wall time that includes the
test blocks (conservative: the test steps are done but not counted; ``test_steps`` says how
many there were). A quick measurement runs the first ``QUICK_EPISODES`` episodes and reports
``train_40k_seconds_extrapolated`` = its time scaled linearly to 40,000 episodes. Early
episodes are longer than late ones on average (the robot times out before it has learned
the way), so the extrapolation tends to overstate the full run's time.
"""

from __future__ import annotations

import time
from typing import Any

from bench.simulator import all_cores
from rlpr.qlambda import LearnConfig
from rlpr.training import (
    TestBlock,
    TrainConfig,
    TrainState,
    new_state,
    run_training,
    spare_core,
    summary,
)
from sim.loading import load_world

FULL_EPISODES = 40_000
QUICK_EPISODES = 4_000
WARM_UP_EPISODES = 200


def benchmark_config(episodes: int = FULL_EPISODES) -> TrainConfig:
    """Office, GRLPR, Eq. (1), perfect lines, sigma = 1 (the defaults otherwise)."""
    return TrainConfig(episodes=episodes, seed=0, learn=LearnConfig(grlpr=True))


def _timed(episodes: int, tests_beside: bool) -> tuple[TrainState, int, float]:
    """One run: its state, its test steps, its seconds."""
    world = load_world("office")
    state = new_state(benchmark_config(episodes), world)
    num_tests = len(world.test_starts)
    test_steps = 0

    def count_test_steps(_state: object, block: TestBlock) -> None:
        nonlocal test_steps
        test_steps += round(block.mean_steps * num_tests)

    start = time.perf_counter()
    run_training(state, on_block=count_test_steps, tests_beside=tests_beside)
    return state, test_steps, time.perf_counter() - start


def measure_training(quick: bool = False) -> dict[str, Any]:
    """Time the protocol as ``rlpr-lab train`` runs it (the test blocks in a second thread
    when there is a second core, :func:`rlpr.training.spare_core`), then on one thread; a
    full run takes about half a minute each, a quick one a few seconds."""
    episodes = QUICK_EPISODES if quick else FULL_EPISODES
    run_training(new_state(benchmark_config(WARM_UP_EPISODES), load_world("office")))  # compile
    # every core, as `rlpr-lab train` has them (`rlpr-lab bench` pins itself to one)
    with all_cores():
        beside = spare_core()
        state, test_steps, seconds = _timed(episodes, beside)
    headline = summary(state)
    scale = FULL_EPISODES / episodes
    suffix = "_extrapolated" if quick else ""
    one: dict[str, Any] = {}
    if not quick:  # the one-thread twin (--quick: a smoke run, one of them)
        alone, _, one_thread = _timed(episodes, False) if beside else (state, 0, seconds)
        if summary(alone)["final_success_rate"] != headline["final_success_rate"]:
            raise RuntimeError("the two runs of the training benchmark differ: a bug")
        one["train_40k_seconds_one_thread"] = round(one_thread, 2)
    return {
        "train_steps_per_s": round(state.steps_done / seconds, 1),
        "train_episodes_measured": state.episodes_done,
        "train_steps": state.steps_done,
        "test_steps": test_steps,
        "train_seconds_measured": round(seconds, 3),
        "train_final_success_rate": headline["final_success_rate"],
        "train_tests_beside": float(beside),
        f"train_40k_seconds{suffix}": round(seconds * scale, 2),
        **one,
    }


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(measure_training(quick="--quick" in sys.argv[1:])))
