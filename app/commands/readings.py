"""``rlpr-lab readings``: the named readings of the paper's unstated numbers, side by side
(the ``--reading NAME`` option the other commands share is :mod:`app.commands.args`'s)."""

from __future__ import annotations

import argparse
from typing import Any


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "readings",
        help="list the readings (named sets of the numbers the paper does not state)",
        description="Every named reading with its value of every choice the paper leaves "
        "open (rlpr/readings.py; how the default was chosen: "
        "docs/results/calibration/PROTOCOL.md). Select one with --reading NAME on train, "
        "evaluate, transfer, reproduce and serve.",
    )
    p.add_argument("--json", action="store_true", help="print the readings as JSON")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import json

    from rlpr.readings import DEFAULT_READING, READINGS

    if args.json:
        print(json.dumps({n: r.model_dump(mode="json") for n, r in READINGS.items()}, indent=2))
        return 0
    names = list(READINGS)
    fields = list(READINGS[names[0]].model_dump())
    head = ["choice", *[f"{n} (default)" if n == DEFAULT_READING else n for n in names]]
    rows = [[f, *[_text(READINGS[n].model_dump(mode="json")[f]) for n in names]] for f in fields]
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    for row in [head, *rows]:
        print("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip())
    return 0


def _text(value: Any) -> str:
    if value is None:
        return "perfect lines"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value).lower() if isinstance(value, bool) else str(value)
