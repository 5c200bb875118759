"""The step profile (``rlpr-lab bench --only profile``, issue 31): its recording is the
engine's training loop, and its stages add up to about a whole step."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from bench.step_profile import NOISE, SUMMARY, measure_profile
from bench.step_recording import OBS, copy_table, record
from bench.step_stages import STAGES
from bench.training import benchmark_config
from rlpr.episodes import learn_episodes, new_stats
from rlpr.kernels import rlpr_code
from sim.config import SimConfig
from sim.loading import load_world


@pytest.mark.slow(seconds=20)  # compiling the recorder on a fresh checkout; ~1 s cached
@pytest.mark.parametrize("rho", [None, 20])
def test_the_recorded_window_is_the_engines_loop(rho: int | None) -> None:
    config = benchmark_config().model_copy(update={"sim": SimConfig(rho=rho)})
    window = record(config, load_world("office"), warm_up=20, min_steps=300)
    table = copy_table(window.start_table)
    steps = learn_episodes(window.arrays, window.params, window.rp, window.lp,
                           copy.deepcopy(window.start_rng), window.buffers(), table,
                           window.traces(), np.zeros((0, 3)), new_stats(window.episodes))
    # the same steps, observations and updates: the engine leaves the same table
    assert steps == window.steps >= 300
    assert table.num_rows == window.end_table.num_rows > window.start_table.num_rows
    np.testing.assert_array_equal(table.values, window.end_table.values)
    np.testing.assert_array_equal(table.coarse, window.end_table.coarse)
    # each observation's stored segments are the ones its psi_r came from
    store, rp = window.store, window.rp
    assert int(store.fill[OBS]) > window.steps * 0.9
    for o in range(int(store.fill[OBS])):
        first, count = store.obs_first[o, 3], store.obs_count[o, 4]
        code = rlpr_code(store.lines[first:first + count], count, rp.split, rp.box_half_size,
                         rp.near_depth)
        assert code == store.obs_code[o] == store.obs_key[o, -1]


@pytest.mark.slow(seconds=40)  # compiling the replays on a fresh checkout; ~2 s cached
def test_the_stages_add_up_to_about_a_whole_step() -> None:
    profile = measure_profile(warm_up=20, min_steps=300, repeats=2, seconds=0.0)
    figures, ranges = profile.figures, profile.ranges
    for prefix, rho in NOISE.items():
        stages = [name for name in STAGES if f"{prefix}us_{name}" in figures]
        assert ("holes_cut" in stages) == (rho is not None)
        for name in [*stages, *SUMMARY]:
            key = f"{prefix}us_{name}"
            low, high = ranges[key]
            assert math.isfinite(figures[key]) and low <= figures[key] <= high, key
            if name not in ("unaccounted", "observe_glue"):
                assert figures[key] > 0, key
        total = sum(figures[f"{prefix}us_{name}"] for name in stages)
        assert figures[f"{prefix}us_sum"] == pytest.approx(total, rel=1e-3, abs=1e-3)
        # a sane factor: each stage is timed on its own, the whole is the engine's loop
        assert 1 / 3 < figures[f"{prefix}us_sum"] / figures[f"{prefix}us_whole"] < 3
        assert figures[f"{prefix}window_steps"] >= 300 and figures[f"{prefix}near_walls"] > 0
    assert figures["step_noisy_segments"] > figures["step_segments"]  # the holes cut lines
    text = "\n".join(profile.lines)
    assert all(label in text for label in [*STAGES.values(), *SUMMARY.values()])


def test_the_command_prints_the_table_and_saves_the_ranges(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    from app.cli import main
    from bench import command, step_profile
    from bench.step_profile import Profile

    # the CLI's wiring only (the measuring is the tests above)
    figures = {"step_us_whole": 9.5, "step_near_walls": 11.0}
    profile = Profile(figures, {"step_us_whole": (9.0, 10.0)}, ["where a step's time goes"])
    monkeypatch.setattr(step_profile, "bench", lambda quick: profile)
    monkeypatch.setattr(command.benchmark, "machine_pace", lambda: 200_000.0)
    assert main(["bench", "--only", "profile", "--quick", "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    printed = json.loads(lines[-1])
    assert {k: printed[k] for k in figures} == figures
    assert printed["ranges"] == {"step_us_whole": [9.0, 10.0]}
    assert "where a step's time goes" in lines
    (row,) = [line for line in lines[:-1] if "step_us_whole" in line]
    assert "µs" in row and "range 9.000-10.000" in row
