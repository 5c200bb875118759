"""The two kinds of jobs of ``rlpr-lab reproduce`` and their configs.

- ``train`` (:func:`train_job`): one training run (``rlpr.training``) in ``out/runs/<key>/``:
  ``config.json``, ``curves.csv``, ``conf.csv`` (Conf(pi') of the Eq. (5) and Eq. (2)
  transfers of the table during training), ``checkpoints/policy-<episodes>.npz``,
  ``policy.npz``, ``summary.json``. An interrupted run continues from its latest checkpoint
  (same numbers, ``rlpr.runs``). With ``init_from`` (the key of another training job, which it
  depends on) unseen observations start at the Eq. (5) transfer Q'(o', a) of that run's final
  policy (``transferred.npz``; Section 5.2, end).
- ``eval`` (:func:`eval_job`): one evaluation (``rlpr.evaluation``) of a checkpoint of a
  finished run, as it is (ad-hoc transfer) or transferred by Eq. (5) / Eq. (2), in
  ``out/evals/<key>/``: ``result.json`` and, if asked, ``trajectories.{json,png,svg}``. It
  depends on its run.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from repro.configs import METHODS, EvalJobConfig, RunConfig, checkpoint_episodes
from repro.sweep import (
    JobError,
    finish_job,
    first_line,
    job_dir,
    job_key,
    read_done,
    write_json,
)


def train_job(config: dict[str, Any], seed: int, out: str) -> dict[str, Any]:
    """One training run into ``out/runs/<key>/``; resumes from its latest checkpoint."""
    try:
        return _train(config, seed, out)
    except Exception as error:  # e.g. WorldError, whose constructor does not unpickle
        raise JobError(f"{type(error).__name__}: {first_line(error)}") from None


def eval_job(config: dict[str, Any], seed: int, out: str) -> dict[str, Any]:
    """Evaluate a checkpoint of a finished run in the target world (``out/evals/<key>/``)."""
    try:
        return _evaluate(config, seed, out)
    except Exception as error:
        raise JobError(f"{type(error).__name__}: {first_line(error)}") from None


def _started(kind: str, config: dict[str, Any], seed: int, out: str
             ) -> tuple[str, Path, dict[str, Any] | None]:
    """The job's key, its folder and, if it has finished, its result."""
    key = job_key(kind, config, seed)
    return key, job_dir(out, kind, key), read_done(out, kind, key)


def _train(config: dict[str, Any], seed: int, out: str) -> dict[str, Any]:
    from rlpr import runs
    from rlpr.policy import save_policy
    from rlpr.training import TrainState, new_state, run_training, summary
    from sim.loading import load_world

    key, folder, done = _started("train", config, seed, out)
    if done is not None:
        return done
    spec = RunConfig.model_validate(config)
    state = new_state(spec.train_config(seed), load_world(spec.world))
    latest = runs.latest_checkpoint(folder)
    conf_rows = _resume(state, latest, folder) if latest is not None else []
    init: dict[str, Any] = {}
    if spec.init_from is not None:
        init = initialise_from_run(state, out, spec.init_from, folder, resumed=latest is not None)
    write_json(folder / "config.json", {"key": key, "seed": seed, "run": config,
                                        "world": spec.world,
                                        "train_config": state.config.model_dump(mode="json")})
    marks = set(checkpoint_episodes(state.config.episodes, state.config.test_every,
                                    spec.checkpoints))

    def on_block(state: TrainState, block: Any) -> None:
        if block.episode % spec.conf_every == 0 or block.episode in marks:
            conf_rows.append(conf_row(state))
        if block.episode in marks:
            runs.save_checkpoint(folder, state)
            write_conf(folder / "conf.csv", conf_rows)

    run_training(state, on_block=on_block)
    save_policy(folder / "policy.npz", state.table, runs.policy_meta(state))
    runs.write_curves(folder, state)
    write_conf(folder / "conf.csv", conf_rows)
    result = {"key": key, "kind": "train", "seed": seed, **summary(state),
              "conf_vote": conf_rows[-1]["conf_vote"] if conf_rows else 0.0,
              "checkpoints": sorted(marks), **init}
    write_json(folder / "summary.json", result)
    return finish_job(folder, result)


def _resume(state: Any, checkpoint: Path, folder: Path) -> list[dict[str, Any]]:
    """Continue ``state`` from ``checkpoint``; the Conf rows written up to it."""
    from rlpr import runs

    runs.restore_state(state, checkpoint, folder / "curves.csv")
    return [r for r in read_conf(folder / "conf.csv") if r["episode"] <= state.episodes_done]


def initialise_from_run(state: Any, out: str, source: str, folder: Path,
                        resumed: bool) -> dict[str, Any]:
    """Start unseen observations of ``state`` at Q'(o', a), the Eq. (5) transfer of the final
    policy of the training job ``source`` (Section 5.2, end); writes ``transferred.npz``.

    Tabular: a new row starts at Q'(o', a) (``table.init``; not in checkpoints, so set again
    on resume). GRLPR: the coarse tiling starts at Q' once (on resume it holds learned values).
    """
    from rlpr.policy import Policy, load_policy, save_transferred
    from rlpr.training import initialise_from_transfer
    from rlpr.transfer import policy_confidence, vote_transfer

    path = job_dir(out, "train", source) / "policy.npz"
    loaded = load_policy(path)
    learned = Policy(loaded.table, loaded.meta)
    _, codes, _ = learned.rows()
    q_prime = vote_transfer(codes, learned.effective_q(), loaded.table.coarse.shape[0])
    initialise_from_transfer(state, q_prime.q, resumed=resumed, source=str(path))
    conf = policy_confidence(q_prime.q)
    save_transferred(folder / "transferred.npz", q_prime,
                     {"method": "vote", "source": source, "variant": loaded.variant,
                      "num_actions": q_prime.num_actions, "conf": conf})
    return {"init_from": source, "init_conf": conf,
            "init_codes_with_data": int(q_prime.has_data.any(axis=1).sum())}


CONF_FIELDS = ("episode", "conf_vote", "conf_weighted", "codes_with_data", "observations")


def conf_row(state: Any) -> dict[str, Any]:
    """Conf(pi') (Eq. 4) of the Eq. (5) and Eq. (2) transfers of the current table."""
    from rlpr.policy import Policy
    from rlpr.transfer import policy_confidence, vote_transfer, weighted_transfer

    policy = Policy(state.table, {"grlpr": state.config.learn.grlpr})
    _, codes, _ = policy.rows()
    q = policy.effective_q()
    num_codes = state.table.coarse.shape[0]
    vote = vote_transfer(codes, q, num_codes)
    weighted = weighted_transfer(codes, q, num_codes)
    return {"episode": state.episodes_done, "conf_vote": policy_confidence(vote.q),
            "conf_weighted": policy_confidence(weighted.q),
            "codes_with_data": int(vote.has_data.any(axis=1).sum()),
            "observations": int(codes.shape[0])}


def write_conf(path: Path, rows: list[dict[str, Any]]) -> None:
    from sim.atomic import atomic_write_bytes

    lines = [",".join(CONF_FIELDS)]
    lines += [",".join(repr(row[f]) for f in CONF_FIELDS) for row in rows]
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())


def read_conf(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    lines = path.read_text().splitlines()
    rows = []
    for line in lines[1:]:
        values = line.split(",")
        row: dict[str, Any] = dict(zip(CONF_FIELDS, values, strict=True))
        rows.append({k: float(v) if k.startswith("conf") else int(v) for k, v in row.items()})
    return rows


def _evaluate(config: dict[str, Any], seed: int, out: str) -> dict[str, Any]:
    from rlpr.evaluation import EvalConfig, evaluate, load_any_policy_with_meta, near_depth_of
    from sim.config import SimConfig
    from sim.loading import load_world

    key, folder, done = _started("eval", config, seed, out)
    if done is not None:
        return done
    spec = EvalJobConfig.model_validate(config)
    checkpoints = job_dir(out, "train", spec.source) / "checkpoints"
    source = checkpoints / f"policy-{spec.checkpoint:07d}.npz"
    start = time.perf_counter()
    policy, meta = load_any_policy_with_meta(source)
    conf = None
    if spec.method != "adhoc":
        policy, conf = _transferred(policy, meta, spec.method)
    sim = SimConfig.model_validate({**meta["train_config"]["sim"], "rho": spec.rho,
                                    "prolongation": 0.0, "sigma": 1.0})
    world = load_world(spec.world)
    evaluation = evaluate(policy, world, sim, EvalConfig(mode="wander", runs=spec.runs,
                                                         steps=spec.steps, seed=seed),
                          near_depth_of(meta), tau_prime=spec.tau_prime)
    result = {"key": key, "kind": "eval", "seed": seed, "source": spec.source,
              "checkpoint": spec.checkpoint, "method": spec.method, "rho": spec.rho,
              "tau_prime": spec.tau_prime, "conf": conf, **evaluation.summary()}
    if spec.trajectories:
        _write_trajectories(folder, evaluation, world, spec, result)
    result["seconds"] = round(time.perf_counter() - start, 3)
    write_json(folder / "result.json", result)
    return finish_job(folder, result)


def _transferred(policy: Any, meta: dict[str, Any], method: str) -> tuple[Any, float]:
    """Eq. (5) or Eq. (2) of a learned policy, as a psi_r-only policy for the evaluation."""
    from rlpr.evaluation import LoadedPolicy
    from rlpr.policy import Policy
    from rlpr.qtable import new_table
    from rlpr.transfer import policy_confidence, vote_transfer, weighted_transfer

    learned = Policy(policy.table, {**meta, "variant": policy.variant})
    _, codes, _ = learned.rows()
    transfer = vote_transfer if method == "vote" else weighted_transfer
    q_prime = transfer(codes, learned.effective_q(), policy.table.coarse.shape[0])
    table = new_table(policy.table.keys.shape[1], q_prime.num_actions, q_prime.num_codes, rows=16)
    table.init[:] = q_prime.q  # every observation is unseen: Q = Q'(psi_r, a)
    return LoadedPolicy(table, False, policy.variant, "rlpr-only"), policy_confidence(q_prime.q)


def _write_trajectories(folder: Path, evaluation: Any, world: Any, spec: EvalJobConfig,
                        result: dict[str, Any]) -> None:
    from rlpr.trajectories import plot_trajectories, save_trajectories_json

    noise = "perfect lines" if spec.rho is None else f"rho = {spec.rho}"
    if spec.tau_prime == "wall":
        noise += ", tau' by wall (what-if)"
    label = f"{METHODS[spec.method]}, checkpoint {spec.checkpoint} episodes"
    title = (f"{world.name}, wander, {noise}: {label}\n{spec.runs} runs, collisions "
             f"{result['collision_rate']:.0%}, mean clearance {result['mean_clearance']:.2f} m")
    save_trajectories_json(folder / "trajectories.json", evaluation, world, label)
    for suffix in (".png", ".svg"):
        plot_trajectories(folder / f"trajectories{suffix}", evaluation, world, title)
