"""``rlpr-lab transfer``: a policy over psi_r alone from a learned policy (Eq. 5 or Eq. 2)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from app.commands.args import add_reading_argument, make_out_dir, path_arg, reading_arg
from app.errors import UserError

METHODS = {"vote": "Eq. (5)", "weighted": "Eq. (2)"}


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "transfer",
        help="transfer a learned policy to the RLPR part alone (Section 5.2)",
        description="Drop the landmark part of a learned policy (policy.npz, tabular or GRLPR; "
        "for GRLPR the effective Q = fine + coarse): for every psi_r code o' average what the "
        "visited observations (c, o') say, by votes (Eq. 5, the robust one) or weighted by "
        "1 / max |Q| (Eq. 2). Writes DIR/policy.npz, a psi_r-only policy that 'rlpr-lab "
        "evaluate' runs in any world and 'rlpr-lab train --init-from' learns from.",
    )
    p.add_argument("--policy", type=path_arg, required=True, metavar="FILE",
                   help="learned policy (policy.npz or a checkpoint)")
    p.add_argument("--method", choices=sorted(METHODS), default="vote",
                   help="vote: Eq. (5); weighted: Eq. (2) (default vote)")
    p.add_argument("--out", type=path_arg, required=True, metavar="DIR", help="output folder")
    add_reading_argument(p, "the reading the transferred policy is to drive under (recorded "
                         "in its file: 'rlpr-lab evaluate' simulates with it; default: the "
                         "source policy's own)")
    p.add_argument("--force", action="store_true",
                   help="replace DIR/policy.npz when it exists (never the policy transferred)")
    p.add_argument("--json", action="store_true", help="print a JSON summary as the last line")
    p.set_defaults(run=run)


def _load_source(path: Path) -> Any:
    """The learned policy (tabular or GRLPR) as an ``rlpr.policy.Policy``."""
    from rlpr.evaluation import load_any_policy_with_meta
    from rlpr.policy import Policy

    try:
        loaded, meta = load_any_policy_with_meta(path)
    except (ValueError, OSError) as error:
        text = str(error).splitlines()[0] if str(error) else f"{path}: not a policy file"
        raise UserError(text) from None
    if loaded.kind == "rlpr-only":
        raise UserError(f"{path}: already a psi_r-only (transferred) policy; transfer needs a "
                        "learned policy (policy.npz of 'rlpr-lab train')")
    return Policy(loaded.table, {**meta, "variant": loaded.variant})


def _refuse_to_replace(target: Path, source: Path, *, force: bool) -> None:
    """A policy already at ``target`` is kept unless ``--force``; the policy being
    transferred, never (it would be lost: the new file holds only the psi_r part)."""
    if target.is_dir():
        raise UserError(f"--out: {target} is a folder; transfer into another folder")
    if not target.exists():
        return
    try:
        same = target.samefile(source)
    except OSError:
        same = False
    if same:
        raise UserError(f"--out: {target} is the policy being transferred and would be "
                        "replaced by its psi_r part: transfer into another folder")
    if not force:
        raise UserError(f"--out: {target} exists already; --force replaces it")


def run(args: argparse.Namespace) -> int:
    from rlpr.policy import save_transferred
    from rlpr.transfer import policy_confidence

    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise UserError(f"--out: {out} exists and is not a folder")
    if (out / "config.json").is_file():  # its policy.npz is the learned one: never replaced
        raise UserError(f"--out: {out} is a training run's folder (it has config.json); its "
                        "policy.npz would be replaced: transfer into another folder")
    _refuse_to_replace(out / "policy.npz", args.policy, force=args.force)
    source = _load_source(args.policy)
    transferred = source.transferred(args.method)
    conf = policy_confidence(transferred.q)
    meta = _meta(args, source, conf)
    make_out_dir(out)
    target = out / "policy.npz"
    try:
        save_transferred(target, transferred, meta)
    except OSError as error:
        raise UserError(f"--out: cannot write {target}: {error.strerror}") from None
    result = {
        "out": str(target), "source": str(args.policy), "method": args.method,
        "equation": METHODS[args.method], "conf": conf,
        "conf_has_data": policy_confidence(transferred.q, transferred.has_data),
        "observations": source.table.num_rows, "codes": transferred.num_codes,
        "codes_with_data": int(transferred.has_data.any(axis=1).sum()),
        "codes_complete": int(transferred.has_data.all(axis=1).sum()),
        "variant": source.variant, "num_actions": transferred.num_actions,
    }
    print(f"{METHODS[args.method]} {args.method} transfer of {args.policy} "
          f"({'GRLPR' if source.grlpr else 'tabular'}, {source.variant}, "
          f"{result['observations']} observations): {result['codes_with_data']} of "
          f"{result['codes']} psi_r codes have data ({result['codes_complete']} for every "
          f"action); Conf(pi') = {conf:.3f} (Eq. 4); wrote {target}")
    if args.json:
        print(json.dumps(result))
    return 0


def _meta(args: argparse.Namespace, source: Any, conf: float) -> dict[str, Any]:
    from rlpr.evaluation import near_depth_of

    src = source.meta
    meta: dict[str, Any] = {
        "source": str(args.policy), "method": args.method, "equation": METHODS[args.method],
        "conf": conf, "variant": source.variant, "num_actions": source.table.values.shape[1],
        "num_rays": source.num_rays, "near_depth": near_depth_of(src),
        "source_grlpr": source.grlpr, "observations": source.table.num_rows,
    }
    for key in ("world", "episodes", "train_config", "reading"):
        if key in src:
            meta[f"source_{key}" if key not in ("train_config", "reading") else key] = src[key]
    if args.reading is not None:
        meta["reading"] = args.reading
        meta["train_config"] = _under_reading(meta.get("train_config") or {},
                                              reading_arg(args.reading),
                                              source.table.values.shape[1] == 5)
    return meta


def _under_reading(train: dict[str, Any], reading: Any, escape: bool) -> dict[str, Any]:
    """``train`` (the source's TrainConfig dump) with its simulator replaced by ``reading``'s;
    the source's training noise (rho, sigma, prolongation) and actions are kept."""
    sim = train.get("sim") or {}
    noise = {k: sim[k] for k in ("rho", "sigma", "prolongation") if k in sim}
    return {**train, "sim": reading.sim(**noise, escape_actions=escape).model_dump(mode="json")}
