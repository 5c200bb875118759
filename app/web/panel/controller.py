"""What the side panel's bigger buttons do: train in the background, save and load policies,
transfer a policy to another world. GUI-free, so tests and the REST API can call it too.

The live learner and the background trainer never share mutable state: a job trains a *copy*
of the session's table (taken in the session thread, :meth:`Session.call`), and when it ends
the session adopts the trained table (:class:`~app.web.session.inbox.AdoptPolicy`); the live run's
own learning since the copy was taken is then replaced.
"""

from __future__ import annotations

import logging
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from app.storage import Storage, default_data_dir
from app.storage_rules import StorageError
from app.web.session.inbox import AdoptPolicy, Play, SetWorld
from app.web.session.job_pool import Job, JobContext, JobPool
from app.web.session.learner import Learner, LearnerSnapshot
from app.web.session.session import Session
from app.web.session.session_reading import policy_reading
from app.web.session.world_view import WorldView, all_world_names, load_world_view
from rlpr.evaluation import LoadedPolicy, load_any_policy
from rlpr.policy import Policy, policy_bytes, save_transferred
from rlpr.qtable import QTable, new_table
from rlpr.regions import num_bits
from rlpr.training import TestBlock, TrainConfig, new_state, run_training, spare_core
from rlpr.transfer import (
    TransferredPolicy,
    policy_confidence,
    vote_transfer,
    weighted_transfer,
)
from sim.config import SimConfig

log = logging.getLogger(__name__)
TIMEOUT = 30.0
TransferMethod = Literal["ad-hoc", "eq2", "eq5"]
TRANSFER_METHODS: dict[str, TransferMethod] = {
    "ad-hoc (GRLPR policy as it is)": "ad-hoc",
    "Eq. 2 (weighted average)": "eq2",
    "Eq. 5 (votes)": "eq5",
}


@dataclass(frozen=True)
class CurvePoint:
    """One test block of a background training, on the session's cumulative episode axis."""

    episode: int
    success_rate: float
    collision_rate: float


@dataclass(frozen=True)
class TransferResult:
    method: TransferMethod
    target: str
    conf: float  # Conf(pi') of Eq. (4)
    observations: int  # observations (c, o') of the source policy
    codes_with_data: int  # psi_r codes o' of pi' with data
    num_codes: int


class TrainingListener:
    """Where a training reports (the info panel implements it)."""

    def training_progress(self, fraction: float, message: str) -> None: ...
    def training_curve(self, points: list[CurvePoint]) -> None: ...


def _meta(snapshot: LearnerSnapshot, grlpr: bool) -> dict[str, object]:
    return {"world": snapshot.world.name, "reading": snapshot.reading, "variant": snapshot.variant,
            "grlpr": grlpr, "num_actions": snapshot.sim.num_actions,
            "num_rays": snapshot.sim.num_rays, "near_depth": snapshot.near_depth,
            "episodes": snapshot.episodes, "source": f"rlpr-lab serve ({snapshot.label})"}


def train_snapshot(snapshot: LearnerSnapshot, episodes: int, ctx: JobContext | None = None,
                   on_block: Callable[[TestBlock], None] | None = None) -> QTable:
    """Train the snapshot's (copied) table for ``episodes`` with the paper's protocol (a
    test block every 100 episodes, fewer if ``episodes`` < 100); returns the trained table."""
    config = TrainConfig(episodes=episodes, test_every=min(100, episodes), seed=snapshot.episodes,
                         variant=snapshot.variant, near_depth=snapshot.near_depth,
                         sim=snapshot.sim, learn=snapshot.learn)
    state = new_state(config, snapshot.world.world, table=snapshot.table)

    def block(_: object, test: TestBlock) -> None:
        if ctx is not None:
            ctx.report(test.episode / episodes, f"{test.episode} / {episodes} episodes")
        if on_block is not None:
            on_block(test)

    run_training(state, episodes, on_block=block,
                 should_stop=(lambda: ctx.cancelled) if ctx is not None else None,
                 tests_beside=spare_core())
    if ctx is not None:
        ctx.raise_if_cancelled()
    return state.table


def transferred_policy(snapshot: LearnerSnapshot, method: TransferMethod) -> TransferredPolicy:
    """Eq. (2) or Eq. (5) of the snapshot's learned table (ValueError if nothing is learned)."""
    if not _has_learned(snapshot.table):
        raise ValueError("nothing learned yet: train or load a learned policy first")
    policy = Policy(snapshot.table, {"grlpr": snapshot.learn.grlpr, "variant": snapshot.variant})
    _, codes, _ = policy.rows()
    transfer = vote_transfer if method == "eq5" else weighted_transfer
    return transfer(codes, policy.effective_q(), snapshot.table.coarse.shape[0])


def rlpr_only_table(snapshot: LearnerSnapshot, q_prime: np.ndarray) -> QTable:
    """An empty table whose initial values are Q'(o', a): every observation reads Q'."""
    table = new_table(snapshot.sim.num_rays + 1, q_prime.shape[1], q_prime.shape[0], rows=16)
    table.init[:] = q_prime
    return table


class SessionController:
    """Background training, policies and transfer for one session."""

    def __init__(self, session: Session, jobs: JobPool, storage: Storage | Path | None,
                 listener: TrainingListener) -> None:
        """``storage``: the app's data folder (the one the REST API uses, so saves share
        its lock), or a folder to open one on (None: the per-user one)."""
        self.session = session
        self.jobs = jobs
        self.storage = storage if isinstance(storage, Storage) else \
            Storage(storage or default_data_dir())
        self.listener = listener
        self.curve: list[CurvePoint] = []
        self.job: Job[QTable] | None = None

    # --- worlds ------------------------------------------------------------------------
    def world_names(self) -> list[str]:
        """The shipped worlds and the user's (``DATA_DIR/worlds``)."""
        return all_world_names(self.storage)

    def open_world(self, name: str) -> WorldView:
        """A shipped or user world by name (ValueError naming the problem)."""
        return load_world_view(self.storage.world_source(name))

    def snapshot(self) -> LearnerSnapshot:
        return self.session.call(Learner.snapshot).result(TIMEOUT)

    # --- training ----------------------------------------------------------------------
    def train(self, episodes: int) -> Job[QTable]:
        """Queue a training of ``episodes`` on a copy of the table; adopted when done."""
        if self.job is not None and not self.job.done():
            raise ValueError("a training of this session is queued or running already")
        snapshot = self.snapshot()
        offset = self.curve[-1].episode if self.curve else 0
        listener = self.listener

        def on_block(test: TestBlock) -> None:
            self.curve.append(CurvePoint(offset + test.episode, test.success_rate,
                                         test.collision_rate))
            listener.training_curve(list(self.curve))

        def run(ctx: JobContext) -> QTable:
            listener.training_progress(0.0, f"training {episodes} episodes…")
            table = train_snapshot(snapshot, episodes, ctx, on_block)
            label = f"trained +{episodes} episodes ({offset + episodes} in the background)"
            self.session.send(AdoptPolicy(table, snapshot.variant, snapshot.learn.grlpr, label,
                                          reading=snapshot.reading))
            last = self.curve[-1] if self.curve else None
            rates = "" if last is None else (
                f": success {last.success_rate:.0%}, collisions {last.collision_rate:.0%}")
            listener.training_progress(1.0, f"done, {episodes} episodes{rates}; the session "
                                       "drives with the trained table now")
            return table

        job = self.jobs.submit(f"train {episodes} episodes", run, owner=self.session.id)
        position = job.info().position
        if position:
            listener.training_progress(0.0, f"queued, place {position} in line")
        self.job = job
        return job

    # --- policies ----------------------------------------------------------------------
    def policy_names(self) -> list[str]:
        return [entry.name for entry in self.storage.list_policies() if entry.kind is not None]

    def save(self, name: str) -> str:
        """Save the session's table as ``DATA_DIR/policies/<name>.npz``; returns the path."""
        storage = self.storage
        snapshot = self.snapshot()
        table, grlpr = snapshot.table, snapshot.learn.grlpr
        if snapshot.kind == "rlpr-only":
            data = _rlpr_only_bytes(table, _meta(snapshot, False))
        else:
            data = policy_bytes(table, _meta(snapshot, grlpr))
        try:
            storage.save_policy(name, data, create=False)
        except StorageError as error:
            raise ValueError(str(error)) from None
        return str(storage.policies_dir / f"{name}.npz")

    def load(self, name: str) -> str:
        """Drive with a saved policy (tabular, GRLPR or rlpr-only); returns a label.
        ValueError (nothing adopted) for a policy that does not fit the session. A policy
        trained under another reading than the session's (its meta, app.web.session.session_reading)
        switches the session to that reading: a policy drives in the simulator and with the
        regions it was learned in."""
        storage = self.storage
        try:
            path = storage.find_policy(name)
            entry = storage.policy_entry(name)
        except StorageError as error:
            raise ValueError(str(error)) from None
        if entry.problem is not None:  # the listing found it broken (a hand-edited meta, say)
            raise ValueError(entry.problem)
        meta = entry.meta
        sim = self.session.state.sim
        # before loading: an rlpr-only table is built as wide as meta says
        if meta.get("num_rays", sim.num_rays) != sim.num_rays:
            raise ValueError(f"policy {name!r} has {str(meta['num_rays'])[:20]} landmark "
                             f"scans, the session {sim.num_rays}")
        loaded = load_any_policy(path)
        check_fits(loaded, sim, f"policy {name!r}")
        label = f"policy {name} ({loaded.kind})"
        reading, before = policy_reading(meta), self.session.state.reading
        state = self.session.send(AdoptPolicy(
            loaded.table, loaded.variant, loaded.grlpr, label,  # type: ignore[arg-type]
            reading=reading)).result(TIMEOUT)
        if reading is None:
            return f"{label}; it names no reading, so it drives under {state.reading}"
        if state.reading != before:
            return f"{label}, under reading {state.reading} (the one it was trained under)"
        return label

    # --- transfer ----------------------------------------------------------------------
    def transfer(self, target: str, method: TransferMethod) -> TransferResult:
        """Build pi' (ad-hoc: the GRLPR policy as it is), switch to ``target`` in test mode
        and play."""
        snapshot = self.snapshot()
        if method == "ad-hoc":
            if not snapshot.learn.grlpr:
                raise ValueError("ad-hoc transfer runs a GRLPR policy as it is: switch GRLPR on "
                                 "and train first, or use Eq. 2 / Eq. 5")
            if not _has_learned(snapshot.table):
                raise ValueError("nothing learned yet: train or load a learned policy first")
            coarse = snapshot.table.coarse
            table, grlpr, conf = snapshot.table, True, policy_confidence(coarse)
            with_data = int(np.any(coarse != 0, axis=1).sum())
            label = f"ad-hoc GRLPR transfer from {snapshot.world.name}"
        else:
            pi = transferred_policy(snapshot, method)
            table, grlpr = rlpr_only_table(snapshot, pi.q), False
            conf, with_data = policy_confidence(pi.q), int(pi.has_data.any(axis=1).sum())
            label = f"{'Eq. 5' if method == 'eq5' else 'Eq. 2'} transfer from {snapshot.world.name}"
        world = self.open_world(target)
        self.session.send(SetWorld(world))
        self.session.send(AdoptPolicy(table, snapshot.variant, grlpr, label, learning=False))
        self.session.send(Play()).result(TIMEOUT)
        return TransferResult(method, world.name, conf, snapshot.table.num_rows, with_data,
                              int(snapshot.table.coarse.shape[0]))


def check_fits(policy: LoadedPolicy, sim: SimConfig, what: str = "the policy") -> None:
    """ValueError unless ``policy``'s table fits a simulator with ``sim``: one key column per
    landmark scan plus psi_r, one value column per action, the psi_r codes of its variant
    (the check of :func:`rlpr.evaluation.evaluate`; the compiled lookup would read out of
    bounds otherwise)."""
    table = policy.table
    if table.keys.shape[1] != sim.num_rays + 1:
        raise ValueError(f"{what} has {table.keys.shape[1] - 1} landmark scans, the session "
                         f"{sim.num_rays}")
    if table.values.shape[1] != sim.num_actions or table.init.shape[1] != sim.num_actions:
        raise ValueError(f"{what} has {table.values.shape[1]} actions, the session "
                         f"{sim.num_actions}")
    if policy.variant not in ("eq1", "split"):
        raise ValueError(f"{what}: unknown RLPR variant {policy.variant!r}")
    codes = 1 << num_bits(policy.variant)  # type: ignore[arg-type]
    if table.init.shape[0] != codes or table.coarse.shape[0] != codes:
        raise ValueError(f"{what}: variant {policy.variant!r} has {codes} psi_r codes, its "
                         f"table {table.init.shape[0]}")


def _has_learned(table: QTable) -> bool:
    """Some visited observation has a non-zero value (a new learner has a row or two of
    zeros: the first observation is inserted before anything is learned)."""
    n = table.num_rows
    return bool(np.any(table.values[:n] != 0) or np.any(table.coarse != 0))


def _rlpr_only_bytes(table: QTable, meta: dict[str, object]) -> bytes:
    has_data = table.init != 0
    policy = TransferredPolicy(q=table.init.copy(), support=has_data.any(axis=1).astype(np.int64),
                               has_data=has_data)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "policy.npz"
        save_transferred(path, policy, dict(meta))
        return path.read_bytes()
