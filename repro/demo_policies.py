"""The policies the visualiser's demos and lessons drive, and what they measure.

``rlpr-lab demo build`` (:func:`build`) trains each :data:`SPECS` entry from scratch with the
paper's protocol (``rlpr.training``, seeded: the same command gives the same policies),
under the simulator's *default* settings plus the entry's own noise, transfers it where the
entry says so (Eq. 5), writes it to ``demos/<name>.npz`` and measures it with
``rlpr.evaluation`` (greedy, seeded). ``demos/manifest.json`` records the settings, the files
(size, SHA-256) and the measurements; ``demos/README.md`` is the same as a table. Re-run the
command whenever the simulator's defaults change: a test compares the manifest's defaults
with the current ones, and the shipped files' results with the manifest's.

The files are the project's policy formats (docs/architecture.md), written compactly so that
all of them stay well under 2 MB: rows sorted by key, landmark ids as int8, Q as float32
(the loader widens them; what is measured is the file as shipped). A GRLPR policy trained
under noise has hundreds of thousands of rows (every flip of psi_r is a new observation):
with ``prune="greedy"`` only the rows where the fine tiling changes the greedy action are
kept (:func:`greedy_rows`): the greedy policy is exactly the trained one, but its Q bars show
only the coarse part in the observations dropped.
"""

from __future__ import annotations

import hashlib
import io
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from rlpr.evaluation import EvalConfig, LoadedPolicy, evaluate, load_any_policy
from rlpr.policy import POLICY_FORMAT, RLPR_ONLY_KIND, Policy
from rlpr.qlambda import LearnConfig
from rlpr.qtable import QTable, table_from_rows
from rlpr.readings import DEFAULT_READING, get_reading
from rlpr.runs import policy_meta
from rlpr.training import TrainConfig, new_state, run_training, summary
from rlpr.transfer import TransferredPolicy, vote_transfer
from sim.atomic import atomic_write_bytes
from sim.config import SimConfig
from sim.loading import load_world

DEMOS_DIR = Path(__file__).resolve().parent.parent / "demos"
"""Where the shipped demo policies live."""
MANIFEST = "manifest.json"
MANIFEST_FORMAT: Literal["rlpr-lab-demos/1"] = "rlpr-lab-demos/1"
MAX_TOTAL_BYTES = 2_000_000
"""All shipped demo policies together stay below this."""

Mode = Literal["goal", "wander"]


class Measure(BaseModel):
    """One evaluation of a demo policy: greedy runs in a world under a noise level."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    world: str
    mode: Mode = "goal"
    rho: int | None = None
    runs: int = Field(320, ge=1, le=10_000)
    seed: int = 0

    def sim(self) -> SimConfig:
        return SimConfig(rho=self.rho)


class PolicySpec(BaseModel):
    """How one demo policy is made."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str
    description: str
    train: TrainConfig
    transfer: Literal["eq5"] | None = None
    prune: Literal["greedy"] | None = None
    measures: tuple[Measure, ...]


def _train(episodes: int, *, rho: int | None = None, variant: Literal["eq1", "split"] = "eq1",
           grlpr: bool = True) -> TrainConfig:
    return TrainConfig(episodes=episodes, seed=0, variant=variant, sim=SimConfig(rho=rho),
                       learn=LearnConfig(grlpr=grlpr))


_SOURCE_RHO = get_reading(DEFAULT_READING).transfer_source_rho
"""The line noise the Eq. (5) demo's tabular source learns under: the default reading's, as
the reproduction's Fig. 8 source (trained with perfect lines instead, the same policy collided
in 29-41 % of the wander runs in loop, wing and annex, against 4-7 % for Fig. 8's)."""

SPECS: tuple[PolicySpec, ...] = (
    PolicySpec(
        name="office-grlpr",
        description="GRLPR, Eq. (1), perfect lines, trained in office (Section 4)",
        train=_train(40_000),
        measures=(Measure(world="office"), Measure(world="office", rho=10))),
    PolicySpec(
        name="office-grlpr-rho10",
        description="GRLPR, Eq. (1), trained in office at rho = 10 (Fig. 5)",
        train=_train(40_000, rho=10), prune="greedy",
        measures=(Measure(world="office", rho=10),)),
    PolicySpec(
        name="office-grlpr-split",
        description="GRLPR, split regions, perfect lines, trained in office: the source of "
        "ad-hoc transfer (Section 5.1)",
        train=_train(40_000, variant="split"),
        measures=(Measure(world="office"), Measure(world="floor", mode="wander", runs=100))),
    PolicySpec(
        name="office-eq5-split",
        description="Eq. (5) transfer of a tabular policy (split regions, trained in office "
        f"at rho = {_SOURCE_RHO}, as Fig. 8's source): a policy over psi_r alone (Section 5.2)",
        train=_train(40_000, rho=_SOURCE_RHO, variant="split", grlpr=False),
        transfer="eq5",
        measures=(Measure(world="loop", mode="wander", runs=100),
                  Measure(world="floor", mode="wander", runs=100),
                  Measure(world="office-angled", mode="wander", runs=100))),
)


class Measurement(BaseModel):
    """What one :class:`Measure` gave."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    measure: Measure
    success_rate: float | None  # goal mode only
    collision_rate: float
    mean_steps: float


class PolicyEntry(BaseModel):
    """One shipped policy in the manifest."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str
    file: str
    description: str
    kind: Literal["tabular", "grlpr", "rlpr-only"]
    variant: Literal["eq1", "split"]
    grlpr: bool
    train: TrainConfig
    transfer: Literal["eq5"] | None
    prune: Literal["greedy"] | None
    rows: int  # observations in the file (after pruning)
    trained_rows: int  # observations the training visited
    final_test_success: float  # mean of the last 10 test blocks of the training
    bytes: int
    sha256: str
    measurements: tuple[Measurement, ...]


class Manifest(BaseModel):
    """``demos/manifest.json``."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    format: Literal["rlpr-lab-demos/1"] = MANIFEST_FORMAT
    command: str = "rlpr-lab demo build"
    sim_defaults: dict[str, Any]  # SimConfig() when built: the simulator's default reading
    policies: tuple[PolicyEntry, ...]

    def entry(self, name: str) -> PolicyEntry:
        for policy in self.policies:
            if policy.name == name:
                return policy
        known = ", ".join(p.name for p in self.policies)
        raise ValueError(f"no demo policy {name!r} (shipped: {known})")


def sim_defaults() -> dict[str, Any]:
    """The simulator's default settings, as the manifest records them."""
    return SimConfig().model_dump(mode="json")


# --- writing the files compactly ---------------------------------------------------------------
def _smallest_int(values: np.ndarray) -> np.ndarray:
    for dtype in (np.int8, np.int16, np.int32):
        info = np.iinfo(dtype)
        if values.size == 0 or (values.min() >= info.min and values.max() <= info.max):
            return values.astype(dtype)
    return values.astype(np.int64)


def _npz(**arrays: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)  # type: ignore[arg-type]
    return buffer.getvalue()


def greedy_rows(table: QTable) -> np.ndarray:
    """(n,) bool: the GRLPR rows whose fine part changes the greedy action, i.e. where
    fine + coarse and coarse alone do not have the same single best action. Dropping the
    others leaves every greedy choice as it was (a dropped row reads 0 + coarse)."""
    n = table.num_rows
    codes = table.keys[:n, -1].astype(np.int64)
    coarse = table.coarse[codes]
    full = table.values[:n] + coarse

    def single_best(q: np.ndarray) -> np.ndarray:
        best = q.max(axis=1, keepdims=True)
        return np.where((q == best).sum(axis=1) == 1, q.argmax(axis=1), -1)

    a, b = single_best(full), single_best(coarse)
    return np.asarray((a != b) | (a < 0) | (b < 0), dtype=bool)


def prune_table(table: QTable, keep: np.ndarray) -> QTable:
    n = table.num_rows
    return table_from_rows(np.asarray(table.keys[:n][keep]), np.asarray(table.values[:n][keep]),
                           np.asarray(table.coarse))


def compact_policy_bytes(table: QTable, meta: dict[str, Any]) -> bytes:
    """A ``rlpr-lab-policy/1`` file of ``table``: the same lookups, fewer bytes."""
    n = table.num_rows
    keys = np.asarray(table.keys[:n])
    order = np.lexsort(keys.T[::-1])
    return _npz(format=np.array(POLICY_FORMAT), meta=np.array(json.dumps(meta, sort_keys=True)),
                obs_landmarks=_smallest_int(keys[order, :-1]),
                obs_rlpr=_smallest_int(keys[order, -1]),
                q=np.asarray(table.values[:n][order], np.float32),
                coarse=np.asarray(table.coarse, np.float32))


def rlpr_only_bytes(policy: TransferredPolicy, meta: dict[str, Any]) -> bytes:
    """An "rlpr-only" file (``rlpr.policy.save_transferred``'s keys), compressed."""
    text = json.dumps({**meta, "kind": RLPR_ONLY_KIND}, sort_keys=True)
    return _npz(format=np.array(POLICY_FORMAT), meta=np.array(text),
                q_rlpr=np.asarray(policy.q, np.float64),
                support=np.asarray(policy.support, np.int64),
                has_data=np.asarray(policy.has_data, np.bool_))


# --- building ----------------------------------------------------------------------------------
def measure(policy: LoadedPolicy, spec: Measure, near_depth: float = 0.5) -> Measurement:
    """Greedy runs of ``policy`` as ``spec`` says (seeded: the same numbers every time)."""
    result = evaluate(policy, load_world(spec.world), spec.sim(),
                      EvalConfig(mode=spec.mode, runs=spec.runs, seed=spec.seed),
                      near_depth).summary()
    return Measurement(measure=spec, success_rate=result.get("success_rate"),
                       collision_rate=result["collision_rate"], mean_steps=result["mean_steps"])


def build_one(spec: PolicySpec, out: Path) -> PolicyEntry:
    """Train, transfer if asked, write ``out/<name>.npz`` and measure it."""
    state = new_state(spec.train, load_world("office"))
    run_training(state)
    meta = {**policy_meta(state), "source": f"rlpr-lab demo build ({spec.name})"}
    meta.pop("rng_state"), meta.pop("test_rng_state")  # not needed to drive; saves bytes
    if spec.transfer == "eq5":
        policy = Policy(state.table, meta)
        _, codes, _ = policy.rows()
        pi = vote_transfer(codes, policy.effective_q(), state.table.coarse.shape[0])
        data = rlpr_only_bytes(pi, {**meta, "transfer": "Eq. (5)",
                                    "num_rays": spec.train.sim.num_rays})
    else:
        table = state.table
        if spec.prune == "greedy":
            table = prune_table(table, greedy_rows(table))
            meta["pruned"] = "greedy: only the rows where the fine tiling changes the greedy action"
        data = compact_policy_bytes(table, meta)
    path = out / f"{spec.name}.npz"
    atomic_write_bytes(path, data)
    loaded = load_any_policy(path)
    return PolicyEntry(
        name=spec.name, file=path.name, description=spec.description, kind=loaded.kind,
        variant=loaded.variant, grlpr=loaded.grlpr, train=spec.train,
        transfer=spec.transfer, prune=spec.prune, rows=loaded.table.num_rows,
        trained_rows=state.table.num_rows,
        final_test_success=summary(state)["final_success_rate"],
        bytes=len(data), sha256=hashlib.sha256(data).hexdigest(),
        measurements=tuple(measure(loaded, m, spec.train.near_depth) for m in spec.measures))


def build(out: Path = DEMOS_DIR, specs: tuple[PolicySpec, ...] = SPECS,
          progress: Callable[[str], None] | None = None) -> Manifest:
    """Build every policy of ``specs`` into ``out``, then write the manifest and README."""
    entries = []
    for spec in specs:
        if progress is not None:
            progress(f"{spec.name}: training {spec.train.episodes} episodes")
        entries.append(build_one(spec, out))
    manifest = Manifest(sim_defaults=sim_defaults(), policies=tuple(entries))
    total = sum(e.bytes for e in entries)
    if total >= MAX_TOTAL_BYTES:
        raise ValueError(f"the demo policies take {total} bytes, more than {MAX_TOTAL_BYTES}: "
                         "train fewer episodes")
    text = json.dumps(manifest.model_dump(mode="json"), indent=2) + "\n"
    atomic_write_bytes(out / MANIFEST, text.encode())
    atomic_write_bytes(out / "README.md", readme(manifest).encode())
    return manifest


def load_manifest(folder: Path = DEMOS_DIR) -> Manifest:
    """``folder/manifest.json``; ValueError naming the file when missing or malformed."""
    path = folder / MANIFEST
    try:
        return Manifest.model_validate_json(path.read_bytes())
    except OSError as error:
        raise ValueError(f"{path}: cannot read it ({error.strerror}); run "
                         "'rlpr-lab demo build'") from None
    except ValueError as error:
        first = str(error).splitlines()
        raise ValueError(f"{path}: not a demo manifest ({' '.join(first[:3])})") from None


def policy_path(name: str, folder: Path = DEMOS_DIR) -> Path:
    return folder / load_manifest(folder).entry(name).file


# --- the README table --------------------------------------------------------------------------
def _rate(value: float | None) -> str:
    return "" if value is None else f"{value:.1%}"


def readme(manifest: Manifest) -> str:
    """``demos/README.md``: what each file is and what it measured."""
    lines = [
        "# Demo policies (generated by `rlpr-lab demo build`; do not edit)",
        "",
        "Trained with the paper's protocol in `office`, seed 0, the simulator's default",
        "settings plus the noise named; measured greedy, seeded (`rlpr.evaluation`: goal runs",
        "cycle the world's fixed test starts, wander runs are 1,000 steps from random starts).",
        "Re-run `rlpr-lab demo build` after changing the simulator's defaults.",
        "",
        "| file | what | episodes | world | noise | mode | runs | success | collisions |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for p in manifest.policies:
        for m in p.measurements:
            s = m.measure
            noise = "perfect lines" if s.rho is None else f"rho = {s.rho}"
            lines.append(f"| `{p.file}` | {p.description} | {p.train.episodes} | {s.world} | "
                         f"{noise} | {s.mode} | {s.runs} | {_rate(m.success_rate)} | "
                         f"{_rate(m.collision_rate)} |")
    lines.append("")
    for p in manifest.policies:
        if p.prune == "greedy":
            lines.append(f"`{p.file}` keeps {p.rows:,} of the {p.trained_rows:,} observations "
                         "its training visited: those where the fine tiling changes the greedy "
                         "action (the greedy policy is the trained one; elsewhere its Q bars "
                         "show the coarse part only).")
    total = sum(p.bytes for p in manifest.policies)
    lines += ["", f"Total size: {total / 1e6:.2f} MB.", ""]
    return "\n".join(lines)
