"""The ``rlpr-lab`` command: a thin layer that parses arguments and calls sim/ and rlpr/.

Each command group lives in ``app/commands/<group>.py`` and exposes ``register(subparsers)``,
adding its parsers with ``set_defaults(run=<function(args) -> int>)``. Packages above ``app``
add groups of their own through the entry-point group :data:`PLUGIN_GROUP` (``rlpr-lab
bench`` is ``bench.command``'s): the CLI finds them at run time and never imports them by name,
so nothing in ``app`` depends on what sits above it.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points

from app.errors import UserError, printable

COMMAND_MODULES = ("world", "demo", "lesson", "train", "evaluate", "transfer", "serve",
                   "record", "reproduce", "readings")
PLUGIN_GROUP = "rlpr_lab.commands"
"""Entry points of command groups from other packages: each names a ``register(subparsers)``."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {printable(message)}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="rlpr-lab",
        description="RLPR Lab: watch and teach how a robot learns to navigate with RLPR "
        "(Frommberger's noise-affected navigation and transfer experiments).",
    )
    subparsers = parser.add_subparsers(title="commands", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"app.commands.{name}")
        except ModuleNotFoundError as error:
            if error.name == f"app.commands.{name}":
                continue  # that command group is not built yet
            raise
        module.register(subparsers)
    for plugin in sorted(entry_points(group=PLUGIN_GROUP), key=lambda point: point.name):
        plugin.load()(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    run = getattr(args, "run", None)
    if run is None:
        parser.print_help()
        return 2
    try:
        code = int(run(args) or 0)
        sys.stdout.flush()  # here, not at exit: a full disk is then a message, too
        return code
    except UserError as error:
        print(f"rlpr-lab: error: {printable(str(error))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rlpr-lab: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `rlpr-lab world list | head`
        sys.stderr.close()
        return 0
    except OSError as error:  # the file system's refusal no command foresaw: a full disk, say
        print(f"rlpr-lab: error: {printable(_os_error(error))}", file=sys.stderr)
        return 2


def _os_error(error: OSError) -> str:
    where = error.filename2 if error.filename2 is not None else error.filename
    what = error.strerror or str(error)
    return f"{where}: {what}" if where is not None else f"cannot write the output: {what}"


if __name__ == "__main__":
    sys.exit(main())
