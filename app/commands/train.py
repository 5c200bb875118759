"""``rlpr-lab train``: headless training with the paper's protocol."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from app.commands import compile_first
from app.commands.args import (
    add_reading_argument,
    add_world_and_noise_arguments,
    first_problem,
    folder_arg,
    load_world_arg,
    make_out_dir,
    path_arg,
    reading_arg,
    refuse_folders,
    sim_config_from_args,
)
from app.errors import UserError, first_line


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "train",
        help="learn the navigation task headless (the paper's protocol)",
        description="Train Watkins' Q(lambda) on RLPR observations: random starts, a greedy "
        "test block every 100 episodes from the world's fixed test poses. Writes "
        "DIR/policy.npz, DIR/config.json, DIR/curves.csv and DIR/curves.png.",
    )
    add_world_and_noise_arguments(p)
    add_reading_argument(p, "the reading of the paper's unstated numbers to train under "
                         "(default: the default reading)")
    p.add_argument("--episodes", type=int, default=40_000, help="training episodes (default 40000)")
    p.add_argument("--grlpr", action="store_true", help="GRLPR tile coding over the landmarks")
    p.add_argument("--variant", choices=["eq1", "split"], default="eq1",
                   help="RLPR regions: Eq. (1) or the split variant of Fig. 2(c) (default eq1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    p.add_argument("--epsilon", type=float, help="exploration rate (default 0.15)")
    p.add_argument("--alpha", type=float, help="step size (default 0.05)")
    p.add_argument("--gamma", type=float, help="discount (default 0.98)")
    p.add_argument("--lam", type=float, help="trace decay lambda (default 0.9)")
    p.add_argument("--accumulating", action="store_true", help="accumulating traces")
    p.add_argument("--checkpoint-every", type=int, default=0, metavar="N",
                   help="save DIR/checkpoints/policy-<episodes>.npz every N episodes (at the "
                   "test block, every 100 episodes, that reaches each multiple of N)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in DIR from its latest checkpoint")
    p.add_argument("--force", action="store_true",
                   help="replace the run DIR holds already (without it, a new run into a "
                   "run's folder is refused)")
    p.add_argument("--init-from", type=path_arg, metavar="FILE",
                   help="a transferred policy (rlpr-lab transfer) that initialises unseen "
                   "observations")
    p.add_argument("--out", type=path_arg, required=True, metavar="DIR", help="output folder")
    p.add_argument("--data-dir", type=folder_arg, metavar="DIR",
                   help="data folder whose worlds/ holds the user worlds --world may name "
                   "(default: the per-user data folder)")
    p.add_argument("--json", action="store_true", help="print a JSON summary as the last line")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def _train_config(args: argparse.Namespace):
    from rlpr.training import TrainConfig

    reading = reading_arg(args.reading)
    learn = {k: v for k, v in (("epsilon", args.epsilon), ("alpha", args.alpha),
                               ("gamma", args.gamma), ("lam", args.lam)) if v is not None}
    try:
        return TrainConfig(
            episodes=args.episodes, seed=args.seed, variant=args.variant,
            near_depth=reading.near_depth, sim=sim_config_from_args(args, reading),
            learn=reading.learn(grlpr=args.grlpr, accumulating=args.accumulating, **learn),
        )
    except ValidationError as error:
        raise UserError("--" + first_problem(error).lstrip("-")) from None


def _apply_init(state: Any, path: Path, resumed: bool) -> None:
    """Start unseen observations at Q'(o', a) from a transferred policy file."""
    from rlpr.policy import load_transferred
    from rlpr.training import initialise_from_transfer

    if not path.is_file():
        raise UserError(f"--init-from: {path}: " + ("a folder, not a policy file" if path.is_dir()
                                                   else "no such policy file"))
    try:
        transferred, _ = load_transferred(path)
    except (ValueError, OSError) as error:
        hint = ("; --init-from takes a transferred policy ('rlpr-lab transfer' writes one)"
                if "missing key 'q_rlpr'" in str(error) else "")
        raise UserError(f"--init-from: {first_line(error)}{hint}") from None
    try:
        initialise_from_transfer(state, transferred.q, resumed=resumed, source=str(path))
    except ValueError as error:
        raise UserError(f"{error}; see --variant") from None


def _prepared_state(args: argparse.Namespace, world: Any, config: Any, out: Path) -> Any:
    """A fresh run, or the run in ``out`` continued from its latest checkpoint."""
    from rlpr import runs
    from rlpr.training import new_state

    state = new_state(config, world)
    # found only at the end, a run's files were half-written; checked before --force
    # removes anything of the old run
    refuse_folders(out, RESULT_FILES)
    if not args.resume:
        _refuse_to_replace(out, force=args.force)
    else:
        checkpoint = runs.latest_checkpoint(out)
        if checkpoint is None:
            raise UserError(f"--resume: no checkpoint in {out / 'checkpoints'}")
        try:
            runs.restore_state(state, checkpoint, out / "curves.csv")
        except ValueError as error:
            raise UserError(str(error)) from None
    init_from = args.init_from
    if args.resume and init_from is None:
        recorded = runs.read_config(out).get("init_from")  # the run was started with one
        init_from = Path(recorded) if recorded else None
    if init_from is not None:
        _apply_init(state, init_from, resumed=args.resume)
    make_out_dir(out)  # its result files were checked above
    runs.write_config(out, state, init_from=str(init_from) if init_from else None)
    return state


RUN_FILES = ("config.json", "policy.npz", "curves.csv", "summary.json", "checkpoints")
"""What a training run's folder holds (any one of them: a run is there)."""
RESULT_FILES = ("config.json", "policy.npz", "curves.csv", "summary.json", "curves.png")
"""The files a run writes into its folder."""


def _refuse_to_replace(out: Path, *, force: bool) -> None:
    """A new run into a run's folder: refused (a 40,000-episode run is not overwritten by a
    repeated command), or, with ``--force``, the old run's files removed first (its
    checkpoints would otherwise be what a later --resume continues)."""
    import shutil

    found = [name for name in RUN_FILES if (out / name).exists()]
    if not found:
        return
    if not force:
        raise UserError(f"--out: {out} holds a training run already ({', '.join(found)}): "
                        "continue it with --resume, replace it with --force, or choose "
                        "another folder")
    try:
        for name in found:
            path = out / name
            shutil.rmtree(path) if path.is_dir() else path.unlink()
        (out / "curves.png").unlink(missing_ok=True)
    except OSError as error:
        raise UserError(f"--force: cannot remove the old run in {out}: {error.strerror}") \
            from None


def _write_results(state: Any, out: Path) -> dict[str, Any]:
    from rlpr import runs
    from rlpr.policy import save_policy
    from rlpr.training import summary
    from sim.atomic import atomic_write_bytes

    config = state.config
    save_policy(out / "policy.npz", state.table, runs.policy_meta(state))
    runs.write_curves(out, state)
    noise = "perfect lines" if config.sim.rho is None else f"rho = {config.sim.rho}"
    title = (f"{state.world.name}, {'GRLPR' if config.learn.grlpr else 'tabular'}, "
             f"{config.variant}, {noise}, sigma = {config.sim.sigma:g}, seed {config.seed}")
    runs.plot_curves(state.curve, out / "curves.png", title)
    result = summary(state)
    result["out"] = str(out)
    atomic_write_bytes(out / "summary.json", (json.dumps(result, indent=2) + "\n").encode())
    return result


def run(args: argparse.Namespace) -> int:
    from rlpr import runs
    from rlpr.training import run_training, spare_core

    if args.episodes < 1:
        raise UserError(f"--episodes: expected a positive number, got {args.episodes}")
    world = load_world_arg(args.world, args.data_dir)
    config = _train_config(args)
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise UserError(f"--out: {out} exists and is not a folder")
    if args.resume and args.force:
        raise UserError("--resume continues the run in --out, --force replaces it: give one")
    every = args.checkpoint_every
    if every < 0:
        raise UserError(f"--checkpoint-every: expected 0 (none) or a number of episodes, got "
                        f"{every}")
    state = _prepared_state(args, world, config, out)
    compile_first(("training",), args.quiet)
    progress = _progress(args, config.episodes, state.episodes_done)
    done = [state.episodes_done]  # episodes at the last block seen

    def on_block(state: Any, block: Any) -> None:
        if progress is not None:
            progress.update(block.episode - progress.n)
            progress.set_postfix(success=f"{block.success_rate:.2f}",
                                 collisions=f"{block.collision_rate:.2f}", refresh=False)
        if every and block.episode // every > done[0] // every:  # a multiple of N reached
            runs.save_checkpoint(out, state)
        done[0] = block.episode

    try:
        run_training(state, on_block=on_block, tests_beside=spare_core())
    finally:
        if progress is not None:
            progress.close()
    try:
        result = _write_results(state, out)
    except OSError as error:
        raise UserError(f"--out: cannot write the results in {out}: {error.strerror}") from None
    if args.json:
        print(json.dumps(result))
    else:
        print(f"success {result['final_success_rate']:.1%}, collisions "
              f"{result['final_collision_rate']:.1%} (mean of the last 10 test blocks); "
              f"{result['episodes']} episodes in {result['seconds']:.1f} s; wrote {out}")
    return 0


def _progress(args: argparse.Namespace, total: int, done: int) -> Any:
    if args.quiet:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="ep", desc="training", file=sys.stderr,
                dynamic_ncols=True, smoothing=0.1)
