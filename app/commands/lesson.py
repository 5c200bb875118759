"""``rlpr-lab lesson``: check lesson files and list the lessons the visualiser offers."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from app.commands.args import add_data_dir_argument, path_arg


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "lesson", help="check and list the guided lessons (lessons/*.toml)",
        description="Guided lessons of the web visualiser: TOML files in lessons/ (shipped) "
        "and DATA_DIR/lessons (your own); docs/lessons.md describes the format.")
    commands = parser.add_subparsers(title="subcommands", metavar="SUBCOMMAND")
    parser.set_defaults(run=lambda _args: _usage(parser))

    check = commands.add_parser(
        "check", help="check lesson files",
        description="Check each FILE: TOML, every field, the worlds and demo policies it "
        "names. One summary line per good file; one line per problem of a bad one (file, "
        "field, what was expected, what was found). Exit 0 when all are good, else 2.")
    check.add_argument("files", nargs="+", type=path_arg, metavar="FILE", help="a lesson file")
    add_data_dir_argument(check)
    check.set_defaults(run=run_check)

    listing = commands.add_parser("list", help="the lessons the visualiser offers")
    add_data_dir_argument(listing)
    listing.set_defaults(run=run_list)


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def _names(args: argparse.Namespace) -> tuple[list[str], list[str], Path]:
    from app.storage import Storage, default_data_dir
    from app.web.session.world_view import all_world_names
    from app.web.teaching.stage import demo_policy_names

    storage = Storage(args.data_dir or default_data_dir())
    return all_world_names(storage), demo_policy_names(), storage.root / "lessons"


def run_check(args: argparse.Namespace) -> int:
    from app.web.teaching.lessons import LessonError, load_lesson

    worlds, policies, _ = _names(args)
    bad = False
    for path in args.files:
        try:
            lesson = load_lesson(path, worlds, policies)
        except LessonError as error:
            bad = True
            for line in error.problems:
                print(line)
            continue
        problems = _scene_problems(lesson, str(path), args.data_dir)
        for line in problems:
            print(line)
        bad = bad or bool(problems)
        if not problems:
            print(f"{path}: ok, '{lesson.title}', {len(lesson.steps)} steps")
    return 2 if bad else 0


def _scene_problems(lesson: Any, source: str, data_dir: Path | None) -> list[str]:
    """What the names alone do not show: a named world that does not load, and a pose off
    the world or on a wall (the step's world, or the last one an earlier step named; a step
    before any world is named runs in whatever world the tab has, and is not checked)."""
    from app.commands.args import load_named_world
    from sim.arrays import world_arrays
    from sim.config import SimConfig
    from sim.loading import WorldError
    from sim.placement import placeable

    radius = SimConfig().robot_radius
    problems: list[str] = []
    loaded: dict[str, Any] = {}
    world = None
    for k, step in enumerate(lesson.steps):
        scene, where = step.scene, f"{source}: steps[{k}].scene"
        if scene.world is not None:
            if scene.world not in loaded:
                try:
                    loaded[scene.world] = load_named_world(scene.world, data_dir)
                except WorldError as error:
                    loaded[scene.world] = None
                    problems.append(f"{where}.world: {scene.world!r} does not load: "
                                    f"{str(error).splitlines()[0]}")
            world = loaded[scene.world]
        if scene.pose is not None and world is not None:
            x, y, _ = scene.pose
            if not placeable(world_arrays(world), radius, x, y):
                problems.append(f"{where}.pose: expected a place in {world.name!r} where the "
                                f"robot ({radius:g} m) fits, inside its bounds and clear of "
                                f"its walls, found ({x:g}, {y:g})")
    return problems


def run_list(args: argparse.Namespace) -> int:
    from app.web.teaching.folders import lesson_label
    from app.web.teaching.lessons import LESSONS_DIR, load_lessons

    worlds, policies, user_dir = _names(args)
    lessons, problems = load_lessons((LESSONS_DIR, user_dir), worlds, policies)
    for k, (name, lesson) in enumerate(lessons.items()):
        print(f"{name}: {lesson_label(k + 1, lesson)} ({len(lesson.steps)} steps)")
    for line in problems:
        print(f"not loaded: {line}")
    return 0
