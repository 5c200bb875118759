"""One module per command group; each exposes ``register(subparsers)``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from app.errors import is_control

if TYPE_CHECKING:
    from app.warmup import Part


def compile_first(parts: Sequence[Part], quiet: bool = False) -> None:
    """Compile the kernels of ``parts`` before a long run (:func:`app.warmup.compile_kernels`),
    so that a new machine's first run says it is compiling instead of sitting silent or at 0 %
    (cached: under a second)."""
    from app.warmup import compile_kernels

    def say(line: str) -> None:
        if not quiet:
            print(f"rlpr-lab: {line}", file=sys.stderr, flush=True)

    compile_kernels(say, parts)


def path_arg(text: str) -> Path:
    """A path argument (argparse ``type``): an empty one is refused, not taken as the
    current folder (``--out ""`` from an unset shell variable would write the run there), and
    so is one holding a control character (a newline or an escape sequence: nearly always a
    pasting accident, and every message naming the file would be garbled by it)."""
    if not text:
        raise argparse.ArgumentTypeError("expected a path, got an empty string")
    control = next((c for c in text if is_control(c)), None)
    if control is not None:
        raise argparse.ArgumentTypeError(f"the path holds the control character "
                                         f"\\x{ord(control):02x}: rename the file")
    return Path(text)


def folder_arg(text: str) -> Path:
    """A folder argument (``--data-dir``): one that exists must be a folder."""
    path = path_arg(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    return path
