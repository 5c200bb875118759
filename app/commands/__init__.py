"""One module per command group; each exposes ``register(subparsers)``."""

from __future__ import annotations

import sys


def compile_first(quiet: bool = False) -> None:
    """Compile the kernels before a long run (:func:`rlpr.warmup.compile_kernels`), so that
    a new machine's first run says it is compiling instead of sitting at 0 % (cached: 0.7 s)."""
    from rlpr.warmup import compile_kernels

    def say(line: str) -> None:
        if not quiet:
            print(f"rlpr-lab: {line}", file=sys.stderr, flush=True)

    compile_kernels(say)
