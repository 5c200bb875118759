"""The measured runs of ``rlpr-lab bench`` as data: ``docs/results/bench/*.json`` and their table.

Each JSON file holds one run: the figures as ``rlpr-lab bench --json`` names them, and about
the run ``date``, ``time``, ``session``, ``run``, ``commit``, ``command``, ``variant`` (what
differs in an A/B), ``machine`` (its pace before and after, ``steal_share``), ``ranges``
(figures stated only as a range over the run's batch) and a ``note``. ``rlpr-lab bench --json
--save docs/results/bench`` writes such a file (:func:`save_run`); ``python -m bench.table``
writes ``README.md`` beside them: one table per kind of benchmark, one row per run.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import re
import shlex
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "bench"
"""Where the runs live in the repository."""

README = "README.md"
META = ("kind", "date", "time", "session", "run", "variant", "commit", "command", "machine",
        "ranges", "note")
"""The keys of a run's file that are not figures."""

SESSIONS = ("first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth",
            "ninth", "tenth", "eleventh", "twelfth", "thirteenth", "fourteenth", "fifteenth",
            "sixteenth", "seventeenth", "eighteenth", "nineteenth", "twentieth")
PREFIXES = (("web_", "web"), ("frame", "frames"), ("soak_", "soak"), ("churn_", "churn"),
            ("train_", "train"))
KIND_ORDER = ("web", "frames", "soak", "churn", "train", "simulator")


class ResultsError(ValueError):
    """A run's file that cannot be read; the message names the file."""


@dataclass(frozen=True)
class Run:
    """One run: where it is stored, what it measured, and what is known about it."""

    path: Path
    kind: str
    figures: dict[str, float]
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)
    meta: dict[str, object] = field(default_factory=dict)

    def text(self, key: str) -> str:
        value = self.meta.get(key)
        return "" if value is None else str(value)

    def machine(self, key: str) -> float | None:
        machine = self.meta.get("machine")
        value = machine.get(key) if isinstance(machine, dict) else None
        return float(value) if isinstance(value, int | float) else None


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _kind(record: dict[str, object], figures: dict[str, float]) -> str:
    """The kind stated, else the ``--only`` names of its command, else its figures' prefix."""
    stated = record.get("kind")
    if isinstance(stated, str) and stated:
        return stated
    command = record.get("command")
    if isinstance(command, str):
        try:
            words = shlex.split(command)
        except ValueError:
            words = command.split()
        only = [w.split("=", 1)[1] for w in words if w.startswith("--only=")]
        only += [b for a, b in itertools.pairwise(words) if a == "--only"]
        if only:
            return "+".join(sorted(set(only)))
        if words[:2] == ["rlpr-lab", "bench"]:
            return "all"
    for name in figures:
        for prefix, kind in PREFIXES:
            if name.startswith(prefix):
                return kind
    return "simulator"


def read_run(path: Path) -> Run:
    """One run's file; :class:`ResultsError` naming it when it is not a run."""
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise ResultsError(f"{path}: not valid JSON: {error.msg} (line {error.lineno}, "
                           f"column {error.colno})") from error
    except (OSError, UnicodeDecodeError) as error:
        raise ResultsError(f"{path}: cannot be read: {error}") from error
    if not isinstance(record, dict):
        raise ResultsError(f"{path}: expected a JSON object, found {type(record).__name__}")
    figures: dict[str, float] = {}
    for name, value in record.items():
        if name in META:
            continue
        if not _is_number(value) or not math.isfinite(value):
            raise ResultsError(f"{path}: figure {name!r} is not a finite number: {value!r}")
        figures[name] = value
    for key in ("machine", "ranges"):
        if not isinstance(record.get(key, {}), dict):
            raise ResultsError(f"{path}: {key!r} must be an object")
    ranges: dict[str, tuple[float, float]] = {}
    for name, bounds in record.get("ranges", {}).items():
        if (not isinstance(bounds, list) or len(bounds) != 2
                or not all(_is_number(b) for b in bounds)):
            raise ResultsError(f"{path}: range {name!r} must be [low, high], got {bounds!r}")
        ranges[name] = (float(bounds[0]), float(bounds[1]))
    meta = {key: record[key] for key in META if key in record}
    return Run(path, _kind(record, figures), figures, ranges, meta)


def read_runs(folder: Path) -> list[Run]:
    """Every ``*.json`` of ``folder``, in the order of :func:`_order`."""
    return sorted((read_run(path) for path in folder.glob("*.json")), key=_order)


def _natural(text: str) -> tuple[tuple[int, object], ...]:
    return tuple((0, int(part)) if part.isdigit() else (1, part)
                 for part in re.split(r"(\d+)", text) if part)


def _order(run: Run) -> tuple[object, ...]:
    session = run.text("session")
    rank = SESSIONS.index(session) if session in SESSIONS else len(SESSIONS)
    return (run.text("date") or "0", rank, run.text("time"), _natural(run.text("run")),
            run.path.name)


def number(value: float) -> str:
    """A figure for the table: whole above 100 (thousands separated), else four digits."""
    if isinstance(value, int):
        return f"{value:,}"
    if abs(value) >= 100:
        return f"{value:,.0f}"
    return f"{value:.1f}" if value.is_integer() else f"{value:.4g}"


def _pace(run: Run) -> str:
    before, after = run.machine("pace_before_steps_per_s"), run.machine("pace_after_steps_per_s")
    if before is None and after is None:
        return ""
    return " -> ".join("?" if v is None else f"{v:,.0f}" for v in (before, after))


def _figure_names(runs: list[Run]) -> list[str]:
    """Every figure of ``runs``, each after the figures some run lists before it (where the
    runs disagree, or say nothing, in the order first met)."""
    names = list(dict.fromkeys(n for run in runs for n in [*run.figures, *run.ranges]))
    before: dict[str, set[str]] = {name: set() for name in names}
    for run in runs:
        for first, second in itertools.pairwise(run.figures):
            before[second].add(first)
    ordered: list[str] = []
    while names:
        done = set(ordered)
        ready = next((n for n in names if before[n] <= done), names[0])
        ordered.append(ready)
        names.remove(ready)
    return ordered


def _cell(run: Run, name: str) -> str:
    if name in run.figures:
        return number(run.figures[name])
    if name in run.ranges:
        low, high = run.ranges[name]
        return f"{number(low)}-{number(high)}"
    return ""


def _escape(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def table(runs: list[Run]) -> list[str]:
    """The Markdown lines of one kind's table and its runs' notes."""
    names = _figure_names(runs)
    about = ["run", "date", "time", "session", "commit"]
    if any(run.text("variant") for run in runs):
        about.append("variant")
    columns = [*about, "pace", "steal", *names]
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for run in runs:
        steal = run.machine("steal_share")
        cells = [f"[{run.path.stem}]({run.path.name})",
                 *(_escape(run.text(key)) for key in about[1:]), _pace(run),
                 "" if steal is None else f"{100 * steal:.1f} %",
                 *(_cell(run, name) for name in names)]
        lines.append("| " + " | ".join(cells) + " |")
    notes: dict[str, list[str]] = {}
    for run in runs:
        note = " ".join(filter(None, (run.text("command") and f"`{run.text('command')}`.",
                                      run.text("note"))))
        notes.setdefault(note, []).append(run.path.stem)
    lines.append("")
    lines += [f"- {', '.join(stems)}: {_escape(note)}" for note, stems in notes.items() if note]
    return lines


def render(runs: list[Run]) -> str:
    """README.md for ``runs``."""
    kinds = sorted({run.kind for run in runs},
                   key=lambda k: (KIND_ORDER.index(k) if k in KIND_ORDER else len(KIND_ORDER), k))
    lines = [
        "<!-- Generated by `python -m bench.table` from the *.json files in this folder. "
        "Do not edit by hand. -->",
        "# Measured runs of `rlpr-lab bench`",
        "",
        "Generated by `python -m bench.table` from the `*.json` files in this folder, one file "
        "a run; do not edit it by hand. Add a run with `rlpr-lab bench --only NAME --json "
        "--save docs/results/bench`, then run `python -m bench.table`.",
        "",
        "Figures are named as `rlpr-lab bench --json` names them (units in the name: `_fps` "
        "frames/s, `_ms`, `_us` microseconds, `_s` seconds, `_per_s`; `_growth` a fraction). "
        "`pace` is the machine's compiled simulator steps/s before and after the run "
        "(`bench.simulator.machine_pace`; figures are comparable only at a similar pace), "
        "`steal` the share of the CPU the host took meanwhile. A range `a-b` is a figure "
        "stated only as the range over the run's batch; an empty cell was not stated. "
        "What the figures mean and why they matter: [docs/web.md](../../web.md).",
    ]
    for kind in kinds:
        of_kind = [run for run in runs if run.kind == kind]
        count = f"{len(of_kind)} run" + ("s" if len(of_kind) != 1 else "")
        lines += ["", f"## {kind}", "", f"{count}.", "", *table(of_kind)]
    return "\n".join(lines) + "\n"


def _write_atomically(path: Path, text: str) -> None:
    """``text`` into ``path`` through a temporary file in the same folder and ``os.replace``."""
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w", encoding="utf-8", newline="\n") as out:
            out.write(text)
            out.flush()
            os.fsync(out.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def write_readme(folder: Path = RESULTS) -> Path:
    """Regenerate ``folder/README.md`` from the runs in ``folder``."""
    path = folder / README
    _write_atomically(path, render(read_runs(folder)))
    return path


def save_run(folder: Path, record: dict[str, object], only: Sequence[str] | None,
             command: str, now: datetime | None = None) -> Path:
    """Write one run (``record`` plus its ``date``, ``time`` and ``command``) as a new file in
    ``folder``, named from the time and the ``--only`` names; never over an existing file
    (``-2``, ``-3``, ... are added), and never half-written (linked from a complete temporary
    file)."""
    now = now or datetime.now(UTC)
    folder.mkdir(parents=True, exist_ok=True)
    saved = {"date": now.strftime("%Y-%m-%d"), "time": now.strftime("%H:%M:%S UTC"),
             "command": command, **record}
    stem = f"{now:%Y-%m-%d-%H%M%S}-{'-'.join(sorted(set(only))) if only else 'all'}"
    handle, temporary = tempfile.mkstemp(dir=folder, prefix=f".{stem}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w", encoding="utf-8", newline="\n") as out:
            out.write(json.dumps(saved, indent=2) + "\n")
            out.flush()
            os.fsync(out.fileno())
        for k in itertools.count(1):
            path = folder / f"{stem}{'' if k == 1 else f'-{k}'}.json"
            if _claim(temporary, path):
                return path
        raise AssertionError("unreachable")
    finally:
        Path(temporary).unlink(missing_ok=True)


def _claim(temporary: str, path: Path) -> bool:
    """Give ``temporary``'s content the name ``path`` unless that name is taken."""
    try:
        os.link(temporary, path)  # atomic, and fails if the name is taken
        return True
    except FileExistsError:
        return False
    except OSError:  # a file system without hard links: reserve the name, then replace it
        try:
            os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            return False
        os.replace(temporary, path)
        return True


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m bench.table",
        description="Write README.md of the benchmark runs from their JSON files.")
    parser.add_argument("--folder", type=Path, default=RESULTS,
                        help="the folder of the runs (default: docs/results/bench)")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if README.md is not current")
    args = parser.parse_args(argv)
    try:
        if args.check:
            current = (args.folder / README).read_text(encoding="utf-8")
            if render(read_runs(args.folder)) != current:
                print(f"{args.folder / README} is not current: run python -m bench.table",
                      file=sys.stderr)
                return 1
            return 0
        print(write_readme(args.folder))
    except (ResultsError, OSError) as error:
        print(f"python -m bench.table: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
