"""One module per command group; each exposes ``register(subparsers)``. The arguments
several groups share are :mod:`app.commands.args`'s."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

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
