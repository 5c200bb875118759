"""``rlpr-lab lesson``: check lesson files and list the lessons the visualiser offers."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from app.commands.world import add_data_dir_argument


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
    check.add_argument("files", nargs="+", type=Path, metavar="FILE", help="a lesson file")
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
    from app.web.stage import demo_policy_names
    from app.web.worlds import all_world_names

    storage = Storage(args.data_dir or default_data_dir())
    return all_world_names(storage), demo_policy_names(), storage.root / "lessons"


def run_check(args: argparse.Namespace) -> int:
    from app.web.lessons import LessonError, load_lesson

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
        print(f"{path}: ok, '{lesson.title}', {len(lesson.steps)} steps")
    return 2 if bad else 0


def run_list(args: argparse.Namespace) -> int:
    from app.web.lessons import LESSONS_DIR, load_lessons
    from app.web.teaching import lesson_label

    worlds, policies, user_dir = _names(args)
    lessons, problems = load_lessons((LESSONS_DIR, user_dir), worlds, policies)
    for k, (name, lesson) in enumerate(lessons.items()):
        print(f"{name}: {lesson_label(k + 1, lesson)} ({len(lesson.steps)} steps)")
    for line in problems:
        print(f"not loaded: {line}")
    return 0
