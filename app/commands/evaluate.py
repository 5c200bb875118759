"""``rlpr-lab evaluate``: greedy runs of any policy in any world (goal or wander mode)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from app.commands import compile_first
from app.commands.args import (
    add_reading_argument,
    add_world_and_noise_arguments,
    folder_arg,
    load_world_arg,
    path_arg,
    reading_arg,
    sim_config_from_args,
)
from app.errors import UserError, first_line


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "evaluate",
        help="run a policy greedily in a world: goal-directed or goal-free wandering",
        description="Greedy runs without learning of a policy file (policy.npz from "
        "'rlpr-lab train', tabular or GRLPR, or a psi_r-only policy from 'rlpr-lab transfer') "
        "in any world. goal: episodes end at the goal, a collision or the step limit; wander: "
        "fixed-length runs that only a collision ends. Noise settings come from this command "
        "line (default perfect lines, sigma 1); the RLPR variant from the policy.",
    )
    p.add_argument("--policy", type=path_arg, required=True, metavar="FILE", help="policy file")
    add_world_and_noise_arguments(p)
    add_reading_argument(p, "simulate the robot, its sensors and their noise model under this "
                         "reading instead of the one the policy was trained under (default: "
                         "the policy's own; its RLPR regions always stay the policy's)")
    p.add_argument("--mode", choices=["goal", "wander"], default="goal",
                   help="goal-directed episodes or goal-free wandering (default goal)")
    p.add_argument("--runs", type=int, default=32, metavar="N", help="number of runs (default 32)")
    p.add_argument("--steps", type=int, metavar="N",
                   help="goal: step limit (default: the one the policy was trained with); "
                   "wander: run length (default 1000)")
    p.add_argument("--starts", choices=["test", "random"],
                   help="the world's test starts or seeded random starts (default: for goal "
                   "the test starts, random ones in a world without any; random for wander)")
    p.add_argument("--seed", type=int, default=0, help="seed of the starts and runs (default 0)")
    p.add_argument("--trajectories", type=path_arg, metavar="PNG",
                   help="plot the runs over the world (.png or .svg) and save them as JSON "
                   "next to it (same name, .json)")
    p.add_argument("--data-dir", type=folder_arg, metavar="DIR",
                   help="data folder whose worlds/ holds the user worlds --world may name "
                   "(default: the per-user data folder)")
    p.add_argument("--json", action="store_true", help="print a JSON summary as the last line")
    p.set_defaults(run=run)


def _eval_config(args: argparse.Namespace) -> Any:
    from rlpr.evaluation import EvalConfig

    names = {"runs": "--runs", "steps": "--steps", "seed": "--seed"}
    try:
        return EvalConfig(mode=args.mode, runs=args.runs, steps=args.steps, starts=args.starts,
                          seed=args.seed)
    except ValidationError as error:
        problem = error.errors()[0]
        where = names.get(str(problem["loc"][0]), str(problem["loc"][0]))
        raise UserError(f"{where}: {problem['msg']} (got {problem.get('input')!r})") from None


def _sim_config(args: argparse.Namespace, meta: dict[str, Any], num_actions: int) -> Any:
    """The policy's training simulator (or ``--reading``'s) with this command line's noise."""
    from sim.config import SimConfig

    noise = sim_config_from_args(args)  # validates --rho, --prolong, --sigma
    if args.escape_actions and num_actions != 5:
        raise UserError(f"--escape-actions: the policy has {num_actions} actions, not 5")
    train_sim = (meta.get("train_config") or {}).get("sim") or {}
    if args.reading is not None:
        train_sim = reading_arg(args.reading).sim().model_dump()
    try:
        return SimConfig.model_validate({**train_sim, "rho": noise.rho, "sigma": noise.sigma,
                                         "prolongation": noise.prolongation,
                                         "escape_actions": num_actions == 5})
    except ValidationError as error:
        problem = error.errors()[0]
        field = ".".join(str(part) for part in problem["loc"])
        raise UserError(f"{args.policy}: meta.train_config.sim.{field}: {problem['msg']} "
                        f"(found {problem.get('input')!r:.60})") from None


def _reading_of(sim: Any, meta: dict[str, Any]) -> str | None:
    """The named reading the evaluation's simulator and the policy's regions follow (None:
    none of them)."""
    from rlpr.evaluation import near_depth_of
    from rlpr.qlambda import LearnConfig
    from rlpr.readings import reading_name

    try:
        learn = LearnConfig.model_validate((meta.get("train_config") or {}).get("learn") or {})
    except ValidationError:
        return None
    return reading_name(sim, near_depth_of(meta), learn)


def _check_output(path: Path | None) -> None:
    if path is None:
        return
    if path.suffix.lower() not in (".png", ".svg"):
        raise UserError("--trajectories: expected a file ending in .png or .svg, "
                        f"got {path.name!r}")
    if path.is_dir():
        raise UserError(f"--trajectories: {path} is a folder")


def run(args: argparse.Namespace) -> int:
    from rlpr.evaluation import evaluate, load_any_policy_with_meta, near_depth_of

    _check_output(args.trajectories)
    config = _eval_config(args)
    world = load_world_arg(args.world, args.data_dir)
    try:
        policy, meta = load_any_policy_with_meta(args.policy)
    except (ValueError, OSError) as error:
        raise UserError(first_line(error)) from None
    sim = _sim_config(args, meta, policy.table.values.shape[1])
    compile_first(("evaluation",))
    try:
        evaluation = evaluate(policy, world, sim, config, near_depth_of(meta))
    except ValueError as error:
        raise UserError(f"{args.policy} in {world.name}: {first_line(error)}") from None
    result: dict[str, Any] = {
        "policy": str(args.policy), "kind": policy.kind, "variant": policy.variant,
        "world": world.name, "reading": _reading_of(sim, meta), "rho": sim.rho,
        "prolongation": sim.prolongation, "sigma": sim.sigma, "steps": config.max_steps(sim),
        "starts": config.start_kind(world), "seed": config.seed, **evaluation.summary(),
    }
    if args.trajectories is not None:
        result["trajectories_json"] = _write_trajectories(args.trajectories, evaluation, world,
                                                          result)
        result["trajectories"] = str(args.trajectories)
    print(_describe(result, meta))
    if args.json:
        print(json.dumps(result))
    return 0


def _write_trajectories(path: Path, evaluation: Any, world: Any, result: dict[str, Any]) -> str:
    from rlpr.trajectories import plot_trajectories, save_trajectories_json

    label = f"{result['policy']} ({result['kind']})"
    noise = "perfect lines" if result["rho"] is None else f"rho = {result['rho']}"
    title = (f"{world.name}, {result['mode']}: {label}, {noise}\n"
             f"{result['runs']} runs, collisions {result['collision_rate']:.0%}")
    json_path = path.with_suffix(".json")
    try:
        save_trajectories_json(json_path, evaluation, world, label)
        plot_trajectories(path, evaluation, world, title)
    except OSError as error:
        raise UserError(f"--trajectories: cannot write {path}: {error.strerror}") from None
    return str(json_path)


def _describe(r: dict[str, Any], meta: dict[str, Any]) -> str:
    noise = "perfect lines" if r["rho"] is None else f"rho = {r['rho']}"
    trained = f", trained in {meta['world']}" if "world" in meta else ""
    head = (f"{r['policy']} ({r['kind']}, {r['variant']}{trained}) in {r['world']}, "
            f"{r['mode']} mode, {noise}, sigma = {r['sigma']:g}: {r['runs']} runs of at most "
            f"{r['steps']} steps from {r['starts']} starts (seed {r['seed']})")
    if r["mode"] == "goal":
        rates = (f"success {r['success_rate']:.1%}, collisions {r['collision_rate']:.1%}, "
                 f"timeouts {r['timeout_rate']:.1%}")
    else:
        rates = f"collisions {r['collision_rate']:.1%}"
    body = (f"{rates}; mean steps {r['mean_steps']:.1f}, mean distance "
            f"{r['mean_distance']:.2f} m, mean clearance {r['mean_clearance']:.3f} m "
            f"(min {r['min_clearance']:.3f}), middle band {r['middle_band_share']:.1%} of the "
            f"corridor steps (in a corridor {r['corridor_share']:.1%} of the steps)")
    lines = [head, body]
    if "trajectories" in r:
        lines.append(f"wrote {r['trajectories']} and {r['trajectories_json']}")
    return "\n".join(lines)
