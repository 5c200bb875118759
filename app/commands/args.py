"""The arguments several commands share: their ``argparse`` types, the options they add the
same way, and the checks and look-ups behind them (``--out``, ``--world``, ``--data-dir``,
``--reading`` and the noise options). A command's own options stay in its module.

Every problem is a :class:`~app.errors.UserError` (or, for an argparse ``type``, an
``ArgumentTypeError``) naming the option.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import ValidationError

from app.errors import UserError, is_control

if TYPE_CHECKING:
    from app.storage import Storage
    from sim.config import SimConfig
    from sim.world import World


# --- argparse types ---------------------------------------------------------------------------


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


# --- --out ------------------------------------------------------------------------------------


def make_out_dir(out: Path, writes: tuple[str, ...] = ()) -> None:
    """``--out`` as a folder, made if missing, where a file can be written, and where none of
    ``writes`` (the names the command will write) is a folder: a clear error where it
    cannot be, before the command's work rather than after it."""
    import tempfile

    if out.exists() and not out.is_dir():
        raise UserError(f"--out: {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UserError(f"--out: cannot make the folder {out}: {error.strerror}") from None
    refuse_folders(out, writes)
    try:
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as error:
        raise UserError(f"--out: cannot write in {out}: {error.strerror}") from None


def refuse_folders(out: Path, names: tuple[str, ...]) -> None:
    """A clear error if any of ``names`` in ``out`` is a folder where a file is written."""
    for name in names:
        if (out / name).is_dir():
            raise UserError(f"--out: {out / name} is a folder, where this command writes a file")


# --- --world and --data-dir -------------------------------------------------------------------


def add_data_dir_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--data-dir", type=folder_arg, default=None, metavar="DIR",
        help="data folder whose worlds/ holds the user worlds (default: the per-user data "
        "folder, as for rlpr-lab serve)",
    )


def storage_for(data_dir: Path | None) -> Storage:
    from app.storage import Storage, default_data_dir

    return Storage(data_dir if data_dir is not None else default_data_dir())


def load_named_world(name: str, data_dir: Path | None) -> World:
    """A shipped world, a user world of the data folder, or a world file, by ``name``."""
    from sim.loading import load_world

    return load_world(storage_for(data_dir).world_source(name))


def load_world_arg(name: str, data_dir: Path | None = None) -> World:
    """A shipped world, a user world of ``data_dir`` (default: the per-user data folder), or
    a world file, by ``--world``."""
    from sim.loading import WorldError

    try:
        return load_named_world(name, data_dir)
    except WorldError as error:
        raise UserError(str(error) or f"cannot load world {name!r}") from None


# --- --reading and the noise options ----------------------------------------------------------


def add_reading_argument(parser: argparse.ArgumentParser, help_text: str) -> None:
    from rlpr.readings import reading_names

    parser.add_argument("--reading", metavar="NAME", choices=reading_names(), default=None,
                        help=f"{help_text} (one of: {', '.join(reading_names())})")


def reading_arg(name: str | None) -> Any:
    """The :class:`~rlpr.readings.Reading` named by ``--reading`` (default: the default one)."""
    from rlpr.readings import DEFAULT_READING, get_reading

    try:
        return get_reading(name or DEFAULT_READING)
    except ValueError as error:
        raise UserError(f"--reading: {error}") from None


def add_world_and_noise_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--world", default="office", help="world name or JSON file (default office)")
    noise = p.add_mutually_exclusive_group()
    noise.add_argument("--perfect-lines", action="store_true",
                       help="perfect line detection (the default)")
    noise.add_argument("--rho", type=int, metavar="R", help="line detection noise level rho")
    p.add_argument("--prolong", type=float, metavar="M", default=0.0,
                   help="prolong each detected line by M metres at both ends (paper: a few cm)")
    p.add_argument("--sigma", type=float, default=1.0, metavar="S",
                   help="landmark reliability: each scan is right with probability S (default 1)")
    p.add_argument("--escape-actions", action="store_true",
                   help="add the spin and back-up escape actions of Section 5.3")


def sim_config_from_args(args: argparse.Namespace, reading: Any = None) -> SimConfig:
    """The simulator of ``reading`` (default: the default reading) with the command line's
    noise settings."""
    reading = reading or reading_arg(None)
    try:
        config: SimConfig = reading.sim(rho=args.rho, prolongation=args.prolong,
                                        sigma=args.sigma, escape_actions=args.escape_actions)
    except ValidationError as error:
        raise UserError(first_problem(error)) from None
    return config


def first_problem(error: ValidationError) -> str:
    """The first problem of a config's ``ValidationError``, by the option that set it."""
    problem = error.errors()[0]
    names = {"rho": "--rho", "prolongation": "--prolong", "sigma": "--sigma"}
    where = ".".join(str(p) for p in problem["loc"])
    return f"{names.get(where, where)}: {problem['msg']} (got {problem.get('input')!r})"
