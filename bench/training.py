"""How fast the training protocol runs (``rlpr-lab bench``: ``train_steps_per_s``,
``train_40k_seconds``).

The run measured is the issue's headline configuration: office, GRLPR, Eq. (1), perfect
lines, sigma = 1, seed 0, a test block every 100 episodes. The clock covers the whole loop
(simulator, RLPR, learner and the test blocks) and nothing else: no file writing, no plotting,
and no compiling (a short warm-up run first loads or builds the numba cache).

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

from rlpr.qlambda import LearnConfig
from rlpr.training import TestBlock, TrainConfig, new_state, run_training, summary
from sim.loading import load_world

FULL_EPISODES = 40_000
QUICK_EPISODES = 4_000
WARM_UP_EPISODES = 200


def benchmark_config(episodes: int = FULL_EPISODES) -> TrainConfig:
    """Office, GRLPR, Eq. (1), perfect lines, sigma = 1 (the defaults otherwise)."""
    return TrainConfig(episodes=episodes, seed=0, learn=LearnConfig(grlpr=True))


def measure_training(quick: bool = False) -> dict[str, Any]:
    """Time the protocol; a full run takes about half a minute, a quick one a few seconds."""
    world = load_world("office")
    episodes = QUICK_EPISODES if quick else FULL_EPISODES
    run_training(new_state(benchmark_config(WARM_UP_EPISODES), world))  # compile or load cache
    state = new_state(benchmark_config(episodes), world)
    num_tests = len(world.test_starts)
    test_steps = 0

    def count_test_steps(_state: object, block: TestBlock) -> None:
        nonlocal test_steps
        test_steps += round(block.mean_steps * num_tests)

    start = time.perf_counter()
    run_training(state, on_block=count_test_steps)
    seconds = time.perf_counter() - start
    headline = summary(state)
    result: dict[str, Any] = {
        "train_steps_per_s": round(state.steps_done / seconds, 1),
        "train_episodes_measured": state.episodes_done,
        "train_steps": state.steps_done,
        "test_steps": test_steps,
        "train_seconds_measured": round(seconds, 3),
        "train_final_success_rate": headline["final_success_rate"],
    }
    if quick:
        result["train_40k_seconds_extrapolated"] = round(seconds * FULL_EPISODES / episodes, 2)
    else:
        result["train_40k_seconds"] = round(seconds, 2)
    return result


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(measure_training(quick="--quick" in sys.argv[1:])))
