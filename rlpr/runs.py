"""A training run on disk: its config, policy, curves, checkpoints, and resuming from them.

``DIR/config.json``    the TrainConfig and the world name
``DIR/policy.npz``     the final policy (rlpr/policy.py)
``DIR/curves.csv``     one row per test block
``DIR/curves.png``     the learning curves
``DIR/checkpoints/policy-<episodes>.npz``  policies during training; their ``meta`` holds the
                       Generator states, so resuming gives the same numbers as an
                       uninterrupted run.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from rlpr.policy import load_policy, save_policy
from rlpr.training import TestBlock, TrainConfig, TrainState, curve_rows
from sim.atomic import atomic_write_bytes

CURVE_FIELDS = [f.name for f in fields(TestBlock)]


def policy_meta(state: TrainState) -> dict[str, Any]:
    from rlpr.readings import reading_name

    c = state.config
    return {
        "world": state.world.name,
        "reading": reading_name(c.sim, c.near_depth, c.learn),
        "variant": c.variant,
        "grlpr": c.learn.grlpr,
        "num_actions": c.sim.num_actions,
        "episodes": state.episodes_done,
        "steps": state.steps_done,
        "seconds": state.seconds,
        "train_config": c.model_dump(mode="json"),
        "rng_state": state.rng.bit_generator.state,
        "test_rng_state": state.test_rng.bit_generator.state,
    }


def write_config(out: Path, state: TrainState, init_from: str | None = None) -> None:
    data = {"world": state.world.name, "train": state.config.model_dump(mode="json"),
            "init_from": init_from}
    atomic_write_bytes(out / "config.json", (json.dumps(data, indent=2) + "\n").encode())


def read_config(out: Path) -> dict[str, Any]:
    """DIR/config.json, or {} when there is none or it is unreadable."""
    try:
        data = json.loads((out / "config.json").read_text())
    except (OSError, ValueError, RecursionError):  # RecursionError: nested past the parser's depth
        return {}
    return data if isinstance(data, dict) else {}


def write_curves(out: Path, state: TrainState) -> None:
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=CURVE_FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(curve_rows(state))
    atomic_write_bytes(out / "curves.csv", text.getvalue().encode())


def read_curves(path: Path, *, non_finite: bool = False) -> list[TestBlock]:
    """The test blocks of a run's ``curves.csv``. ValueError saying what is wrong with the
    file (a missing column, a cell that is not a number, a rate outside 0..1, and, unless
    ``non_finite``, a NaN or an infinity), without its path: the caller names the file as
    its user knows it."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [k for k in CURVE_FIELDS if k not in (reader.fieldnames or ())]
        if missing:
            raise ValueError(f"it has no column {missing[0]!r}")
        blocks = []
        for line, row in enumerate(reader, start=2):
            values: dict[str, Any] = {}
            for k in CURVE_FIELDS:
                cell = row[k]
                try:
                    value = float(cell)
                except (TypeError, ValueError):
                    raise ValueError(f"line {line}: {k} is {cell!r}, not a number") from None
                if not math.isfinite(value):
                    if non_finite and k != "episode":
                        values[k] = value
                        continue
                    raise ValueError(f"line {line}: {k} is {cell}, expected a finite number")
                if k.endswith("_rate") and not 0 <= value <= 1:
                    raise ValueError(f"line {line}: {k} is {cell}, expected a rate from 0 to 1")
                values[k] = int(value) if k in ("episode", "observations") else value
            blocks.append(TestBlock(**values))
    return blocks


def save_checkpoint(out: Path, state: TrainState) -> Path:
    """The curves first, then the policy: a run stopped between the two writes resumes from
    the checkpoint before, whose blocks the curves hold (the other way round, it would resume
    from this one with the blocks since the one before missing)."""
    path = out / "checkpoints" / f"policy-{state.episodes_done:07d}.npz"
    write_curves(out, state)
    save_policy(path, state.table, policy_meta(state))
    return path


def latest_checkpoint(out: Path) -> Path | None:
    found = sorted((out / "checkpoints").glob("policy-*.npz"))
    return found[-1] if found else None


def config_differences(saved: TrainConfig, now: TrainConfig) -> list[str]:
    """Each setting where two configurations differ, as ``"learn.alpha: 0.2 in the
    checkpoint, 0.1 now"`` (dotted field paths, in the configuration's order)."""
    found: list[str] = []

    def walk(a: Any, b: Any, path: str) -> None:
        if isinstance(a, dict) and isinstance(b, dict):
            for key in dict.fromkeys([*a, *b]):
                walk(a.get(key), b.get(key), f"{path}.{key}" if path else str(key))
        elif a != b:
            found.append(f"{path}: {json.dumps(a)} in the checkpoint, {json.dumps(b)} now")

    walk(saved.model_dump(mode="json"), now.model_dump(mode="json"), "")
    return found


def restore_state(state: TrainState, checkpoint: Path, curves: Path | None) -> TrainState:
    """Continue ``state`` (a fresh run of the same config) from a checkpoint."""
    policy = load_policy(checkpoint)
    meta = policy.meta
    if "rng_state" not in meta:
        raise ValueError(f"{checkpoint}: not a training checkpoint (no Generator state)")
    saved = TrainConfig.model_validate(meta["train_config"])
    differences = config_differences(saved.model_copy(update={"episodes": state.config.episodes}),
                                     state.config)
    if differences:
        shown = "; ".join(differences[:3]) + ("; ..." if len(differences) > 3 else "")
        raise ValueError(f"{checkpoint}: was trained with another configuration than this run "
                         f"({shown})")
    if meta.get("world") != state.world.name:  # the table and the curves are that world's
        raise ValueError(f"{checkpoint}: was trained in world {meta.get('world')!r}, not "
                         f"{state.world.name!r} (give that world's --world)")
    state.table = policy.table
    state.rng.bit_generator.state = meta["rng_state"]
    state.test_rng.bit_generator.state = meta["test_rng_state"]
    state.episodes_done = int(meta["episodes"])
    state.steps_done = int(meta["steps"])
    state.seconds = float(meta["seconds"])
    if curves is not None and curves.is_file():
        try:
            blocks = read_curves(curves)
        except ValueError as error:
            raise ValueError(f"{curves}: {error}") from None
        state.curve = [b for b in blocks if b.episode <= state.episodes_done]
        every = state.config.test_every
        missing = sorted(set(range(every, state.episodes_done + 1, every))
                         - {b.episode for b in state.curve})
        if missing:
            raise ValueError(
                f"{curves}: has no test blocks for episodes {missing[0]}-{missing[-1]}, before "
                f"the checkpoint at {state.episodes_done} (the run was stopped while writing "
                f"them); delete {checkpoint.name} and the checkpoints after it to resume from "
                "an earlier one")
    return state


def plot_curves(curves: list[TestBlock], out: Path, title: str = "") -> None:
    """Success and collision rates of the test blocks over training episodes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    episodes = np.array([b.episode for b in curves])
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharex=True)
    for ax, key, label in ((axes[0], "success_rate", "test success"),
                           (axes[1], "collision_rate", "test collisions")):
        values = np.array([getattr(b, key) for b in curves])
        ax.plot(episodes, values, color="0.75", lw=0.8, label="per test block")
        window = min(10, len(values))
        if window > 1:
            smooth = np.convolve(values, np.ones(window) / window, mode="valid")
            ax.plot(episodes[window - 1:], smooth, color="C0" if key == "success_rate" else "C3",
                    lw=1.8, label=f"mean of {window} blocks")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("training episodes")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc="center right", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format=out.suffix.lstrip(".") or "png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(out, buffer.getvalue())
