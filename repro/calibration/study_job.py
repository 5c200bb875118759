"""One job of the calibration: a training run of one reading, and for an Eq. (5) source its
transfer and wander evaluations, all in one job (``out/jobs/<key>/``).

A job's ``done.json`` holds every figure the study needs, so the committed ``done.json`` files
(``docs/results/calibration/jobs/``, the layout of ``DIR/jobs/``) are enough to resume the
study or redraw the atlas: no job depends on another's policy files. Keys hash the full
reading (every value), the condition and the seed, so they do not change when an unrelated
config field is added.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from repro.jobs import conf_row, write_conf
from repro.sweep import JobError, finish_job, job_dir, job_key, read_done, write_json
from rlpr.readings import Reading

KIND = "cal"
SOURCE_WORLD = "office"  # [paper] every source is trained in the world of Fig. 1
WANDER_RUNS, WANDER_STEPS = 32, 1_000  # the protocol of reproduce's Eq. (5) evaluations
EVALUATIONS: tuple[tuple[str, int | None], ...] = (
    ("office", None),  # the calibration claim: Eq. (5) in its own training world
    ("loop", None), ("loop", 10), ("wing", None), ("wing", 10), ("annex", None), ("annex", 10),
    ("floor", None),  # the stress world, reported only
)
"""(world, target rho) of every wander evaluation of an Eq. (5) source."""
CHECKPOINT_EVERY = 5_000  # episodes between resume points of a running job


class CalibrationRun(BaseModel):
    """The config of one calibration job (the seed is passed beside it)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    reading: dict[str, Any] = Field(description="Every field of the Reading.")
    kind: Literal["fig5", "source"] = Field(
        description="fig5: GRLPR, Eq. (1) (Section 4); source: tabular, split regions "
        "(Section 5's Eq. (5) sources).")
    rho: int | None = Field(description="Line noise of the training run; None: perfect lines.")
    episodes: int = Field(ge=100)
    evaluate: bool = Field(False, description="Transfer by Eq. (5) and wander (EVALUATIONS).")
    eval_runs: int = Field(WANDER_RUNS, ge=1, description="Wander runs per evaluation.")
    eval_steps: int = Field(WANDER_STEPS, ge=1, description="Steps per wander run.")


def calibration_job(config: dict[str, Any], seed: int, out: str) -> dict[str, Any]:
    """Run one calibration job into ``out/jobs/<key>/`` (resumes a started one)."""
    try:
        return _run(config, seed, out)
    except Exception as error:
        text = str(error).splitlines()[0] if str(error) else ""
        raise JobError(f"{type(error).__name__}: {text}") from None


def _train_config(spec: CalibrationRun, reading: Reading, seed: int) -> Any:
    from rlpr.training import TrainConfig

    fig5 = spec.kind == "fig5"
    return TrainConfig(episodes=spec.episodes, seed=seed, variant="eq1" if fig5 else "split",
                       near_depth=reading.near_depth, sim=reading.sim(rho=spec.rho),
                       learn=reading.learn(grlpr=fig5))


def _run(config: dict[str, Any], seed: int, out: str) -> dict[str, Any]:
    from rlpr import runs
    from rlpr.training import TrainState, new_state, run_training, summary
    from sim.loading import load_world

    key = job_key(KIND, config, seed)
    done = read_done(out, KIND, key)
    if done is not None:
        return done
    spec = CalibrationRun.model_validate(config)
    reading = Reading.model_validate(spec.reading)
    folder = job_dir(out, KIND, key)
    start = time.process_time()
    state = new_state(_train_config(spec, reading, seed), load_world(SOURCE_WORLD))
    conf_rows: list[dict[str, Any]] = []
    latest = runs.latest_checkpoint(folder)
    if latest is not None:
        runs.restore_state(state, latest, folder / "curves.csv")
        conf_rows = _read_conf_upto(folder, state.episodes_done)
    write_json(folder / "config.json", {"key": key, "seed": seed, "job": config,
                                        "train": state.config.model_dump(mode="json")})

    def on_block(state: TrainState, block: Any) -> None:
        if spec.kind == "source" and block.episode % 1_000 == 0:
            conf_rows.append(conf_row(state))
        if block.episode % CHECKPOINT_EVERY == 0 and block.episode < state.config.episodes:
            runs.save_checkpoint(folder, state)
            write_conf(folder / "conf.csv", conf_rows)

    run_training(state, on_block=on_block)
    runs.write_curves(folder, state)
    result: dict[str, Any] = {"key": key, "kind": KIND, "seed": seed, "job": config,
                              **summary(state),
                              "mean_success_over_training": float(np.mean(
                                  [b.success_rate for b in state.curve]))}
    if spec.kind == "source":
        if not conf_rows or conf_rows[-1]["episode"] != state.episodes_done:
            conf_rows.append(conf_row(state))
        write_conf(folder / "conf.csv", conf_rows)
        result["conf_vote"] = conf_rows[-1]["conf_vote"]
        result["conf_weighted"] = conf_rows[-1]["conf_weighted"]
    if spec.evaluate:
        result["evals"] = evaluate_eq5(state, reading, seed, spec.eval_runs, spec.eval_steps)
    shutil.rmtree(folder / "checkpoints", ignore_errors=True)
    result["core_seconds"] = round(time.process_time() - start, 3)
    return finish_job(folder, result)


def _read_conf_upto(folder: Path, episodes: int) -> list[dict[str, Any]]:
    from repro.jobs import read_conf

    return [r for r in read_conf(folder / "conf.csv") if r["episode"] <= episodes]


def evaluate_eq5(state: Any, reading: Reading, seed: int, runs: int = WANDER_RUNS,
                 steps: int = WANDER_STEPS) -> dict[str, dict[str, float]]:
    """The Eq. (5) transfer of a tabular table, wandering in every world of EVALUATIONS."""
    from rlpr.evaluation import EvalConfig, LoadedPolicy, evaluate
    from rlpr.policy import Policy
    from rlpr.qtable import new_table
    from rlpr.transfer import policy_confidence, vote_transfer
    from sim.loading import load_world

    learned = Policy(state.table, {"grlpr": False, "variant": state.config.variant})
    _, codes, _ = learned.rows()
    q_prime = vote_transfer(codes, learned.effective_q(), state.table.coarse.shape[0])
    table = new_table(state.table.keys.shape[1], q_prime.num_actions, q_prime.num_codes, rows=16)
    table.init[:] = q_prime.q  # every observation is unseen: Q = Q'(psi_r, a)
    policy = LoadedPolicy(table, False, state.config.variant, "rlpr-only")
    found: dict[str, dict[str, float]] = {}
    for world_name, rho in EVALUATIONS:
        sim = reading.sim(rho=rho)
        evaluation = evaluate(policy, load_world(world_name), sim,
                              EvalConfig(mode="wander", runs=runs, steps=steps, seed=seed),
                              reading.near_depth)
        s = evaluation.summary()
        found[eval_name(world_name, rho)] = {
            k: float(s[k]) for k in ("collision_rate", "collisions_per_100m", "mean_clearance",
                                     "middle_band_share", "mean_distance")}
    found["conf"] = {"conf_vote": float(policy_confidence(q_prime.q))}
    return found


def eval_name(world: str, rho: int | None) -> str:
    return f"{world}/{'perfect' if rho is None else f'rho{rho}'}"
