"""``rlpr-lab world``: validate, list and render world files."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from app.commands.args import add_data_dir_argument, load_named_world, path_arg, storage_for
from app.errors import UserError
from sim.loading import WorldError, load_world
from sim.validate import reachability
from sim.world import World


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``world`` and its subcommands."""
    parser = subparsers.add_parser(
        "world",
        help="validate, list and render world files",
        description="World files: JSON in worlds/ (units: metres, radians). A FILE is a path "
        "or the name of a shipped world (see 'rlpr-lab world list').",
    )
    commands = parser.add_subparsers(title="subcommands", metavar="SUBCOMMAND")
    parser.set_defaults(run=lambda _args: _usage(parser))

    validate = commands.add_parser(
        "validate",
        help="check world files and summarise them",
        description="Check each FILE (format, geometry, goal reachable by the robot disc). "
        "Prints one summary line per good file; for a bad one, one line per problem naming "
        "the field, what was expected and what was found. Exit 0 when all are good, else 2.",
    )
    validate.add_argument("files", nargs="+", metavar="FILE", help="world file or world name")
    add_data_dir_argument(validate)
    validate.set_defaults(run=run_validate)

    listing = commands.add_parser(
        "list", help="list the shipped and the user worlds",
        description="List the shipped worlds, then the user worlds of the data folder "
        "(marked 'user').",
    )
    add_data_dir_argument(listing)
    listing.set_defaults(run=run_list)

    render = commands.add_parser(
        "render",
        help="draw a world as PNG or SVG",
        description="Draw FILE: walls coloured by landmark, goal (green), start regions "
        "(blue), test starts (arrows) and a scale bar.",
    )
    render.add_argument("file", metavar="FILE", help="world file or world name")
    add_data_dir_argument(render)
    render.add_argument(
        "--out", required=True, type=path_arg, metavar="PNG", help="output picture (.png or .svg)"
    )
    render.set_defaults(run=run_render)


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def summary(world: World) -> str:
    """One line: name, walls, landmarks, goal area, reachability."""
    import shapely

    reach = reachability(world)
    landmarks = f"{len(world.walls)} landmarks" if world.landmarks else "no landmarks"
    area = shapely.Polygon(world.goal).area
    reachable = (
        f"goal reachable from {100 * reach.reached_share:.0f}% of the start area"
        if reach.reachable
        else "goal NOT reachable"
    )
    regions = len(world.start_regions)
    return (
        f"{world.name}, {len(world.walls)} walls, {landmarks}, goal {area:.2f} m², "
        f"{regions} start region{'s' * (regions != 1)}, {len(world.test_starts)} test starts, "
        f"{reachable}"
    )


def run_validate(args: argparse.Namespace) -> int:
    failed = False
    for name in args.files:
        try:
            world = load_named_world(name, args.data_dir)
        except WorldError as error:
            failed = True
            for line in error.lines():
                print(line, file=sys.stderr)
            continue
        print(f"{name}: ok: {summary(world)}")
    return 2 if failed else 0


def run_list(args: argparse.Namespace) -> int:
    storage = storage_for(args.data_dir)
    for entry in storage.list_worlds():
        marker = "" if entry.origin == "built-in" else "(user) "
        try:
            world = load_world(entry.path)
        except WorldError as error:
            print(f"{entry.name:<20} {marker}broken ({error})")
            continue
        first = world.description.split(". ")[0].rstrip(".") or "no description"
        if len(first) > 100:
            first = first[:97] + "..."
        print(f"{entry.name:<20} {marker}{first}")
    for path in storage.shadowed_worlds():
        print(f"rlpr-lab: note: {path} is not offered: {path.stem!r} is a shipped world's "
              "name; rename the file to use it", file=sys.stderr)
    return 0


def run_render(args: argparse.Namespace) -> int:
    from sim.render import render_world

    out: Path = args.out
    if out.suffix.lower() not in (".png", ".svg"):
        raise UserError(f"--out: expected a file ending in .png or .svg, found {str(out)!r}")
    try:
        world = load_named_world(args.file, args.data_dir)
    except WorldError as error:
        raise UserError(str(error)) from None
    try:
        render_world(world, out)
    except OSError as error:
        raise UserError(f"{out}: cannot write it ({error.strerror or error})") from None
    print(f"wrote {out}")
    return 0
