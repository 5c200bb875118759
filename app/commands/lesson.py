"""``rlpr-lab lesson``: check lesson files and list the lessons the visualiser offers."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from app.commands.args import add_data_dir_argument, add_reading_argument, path_arg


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
        "names, every pose (in its world, clear of the walls), and what every step promises "
        "on screen (expect), computed with the simulator at the step's scene. One summary "
        "line per good file; every problem of a bad one, one line each (file, field, what "
        "was expected, what was found). Exit 0 when all are good, else 2.")
    check.add_argument("files", nargs="+", type=path_arg, metavar="FILE", help="a lesson file")
    add_data_dir_argument(check)
    add_reading_argument(check, "the reading a tab learns under when the check computes psi_r "
                         "(default: the default reading; a demo policy's own where a step "
                         "adopts one)")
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
    from app.commands.args import load_named_world
    from app.web.teaching.lesson_check import lesson_problems
    from app.web.teaching.lessons import LessonError, check_references, read_lesson
    from app.web.teaching.stage import demo_policy, demo_policy_reading
    from rlpr.readings import DEFAULT_READING

    reading = args.reading or DEFAULT_READING
    worlds, policies, _ = _names(args)
    bad = False
    for path in args.files:
        try:
            lesson, source = read_lesson(path)
        except LessonError as error:  # not TOML, or fields wrong: nothing more to check
            bad = True
            for line in error.problems:
                print(line)
            continue
        problems = check_references(lesson, source, worlds, policies)
        problems += lesson_problems(lesson, source, reading, args.data_dir, load_named_world,
                                    demo_policy, demo_policy_reading)
        for line in problems:
            print(line)
        bad = bad or bool(problems)
        if not problems:
            promised = sum(not step.expect.empty for step in lesson.steps)
            asked = [step.question for step in lesson.steps if step.question is not None]
            computed = sum(question.kind != "choice" for question in asked)
            print(f"{path}: ok, '{lesson.title}', {len(lesson.steps)} steps, "
                  f"{promised} of them promising what is on screen, each computed; "
                  f"{len(asked)} question{'s' * (len(asked) != 1)}, {computed} answer"
                  f"{'s' * (computed != 1)} computed")
    return 2 if bad else 0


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
