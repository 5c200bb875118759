"""``rlpr-lab demo``: build and list the policies the visualiser's demos and lessons drive."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from app.commands import compile_first
from app.commands.args import make_out_dir, path_arg
from app.errors import UserError


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "demo", help="build or list the demo policies (shipped in demos/)",
        description="The policies the web visualiser's demos and lessons drive. They ship "
        "in demos/; 'build' makes them again from the project's own seeded training under "
        "the simulator's default settings (run it after changing those).")
    commands = parser.add_subparsers(title="subcommands", metavar="SUBCOMMAND")
    parser.set_defaults(run=lambda _args: _usage(parser))

    build = commands.add_parser(
        "build", help="train, transfer and measure every demo policy (a few minutes)",
        description="Train each demo policy from scratch in office (seed 0, the paper's "
        "protocol), transfer where it says so (Eq. 5), write DIR/<name>.npz, measure it "
        "(greedy, seeded) and write DIR/manifest.json and DIR/README.md. The same command "
        "gives the same policies.")
    build.add_argument("--out", type=path_arg, default=None, metavar="DIR",
                       help="output folder (default: the shipped demos/)")
    build.add_argument("--only", action="append", metavar="NAME",
                       help="build only this policy (repeatable; the manifest then lists "
                       "only these)")
    build.set_defaults(run=run_build)

    listing = commands.add_parser("list", help="the shipped demo policies and their results")
    listing.set_defaults(run=run_list)


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def run_build(args: argparse.Namespace) -> int:
    from repro.demo_policies import DEMOS_DIR, MANIFEST, SPECS, build

    out: Path = DEMOS_DIR if args.out is None else args.out
    specs = SPECS
    if args.only:
        known = {s.name for s in SPECS}
        unknown = sorted(set(args.only) - known)
        if unknown:
            raise UserError(f"--only: no demo policy {unknown[0]!r} (known: "
                            f"{', '.join(sorted(known))})")
        specs = tuple(s for s in SPECS if s.name in args.only)
    make_out_dir(out, (*(f"{s.name}.npz" for s in specs), MANIFEST, "README.md"))
    compile_first(("training", "evaluation"))
    start = time.monotonic()

    def progress(message: str) -> None:
        print(f"[{time.monotonic() - start:6.1f} s] {message}", file=sys.stderr, flush=True)

    try:
        manifest = build(out, specs, progress)
    except (OSError, ValueError) as error:
        raise UserError(str(error).splitlines()[0]) from None
    _print(manifest)
    print(f"wrote {out / 'manifest.json'} and {out / 'README.md'}")
    return 0


def run_list(args: argparse.Namespace) -> int:
    from repro.demo_policies import load_manifest

    try:
        manifest = load_manifest()
    except ValueError as error:
        raise UserError(str(error)) from None
    _print(manifest)
    return 0


def _print(manifest: Any) -> None:
    for policy in manifest.policies:
        print(f"{policy.name}: {policy.description} ({policy.kind}, {policy.variant}, "
              f"{policy.train.episodes} episodes, {policy.bytes / 1e3:.0f} kB)")
        for m in policy.measurements:
            s = m.measure
            noise = "perfect lines" if s.rho is None else f"rho {s.rho}"
            success = "" if m.success_rate is None else f"success {m.success_rate:.1%}, "
            print(f"  {s.world}, {noise}, {s.mode} x {s.runs}: {success}"
                  f"collisions {m.collision_rate:.1%}")
