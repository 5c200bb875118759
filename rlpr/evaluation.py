"""Greedy evaluation of any policy in any world: goal-directed runs and goal-free wandering.

Every kind of policy runs through the same :class:`~rlpr.qtable.QTable` lookup as training's
test blocks (``rlpr.episodes``): a tabular or GRLPR policy as it was saved; a policy over psi_r
alone (``rlpr-lab transfer``) as an *empty* table whose ``init`` is Q'(o', a), so every
observation is unseen and reads ``init[psi_r]``. Ad-hoc GRLPR transfer (Section 5.1) is a
GRLPR policy run as it is in another world: landmark vectors it never saw fall to
``init`` (0) + ``coarse[psi_r]``. A tabular policy also runs anywhere, but its keys hold the
training world's landmark ids, which mean nothing elsewhere (the paper's point).

Modes (``docs/evaluation.md``):

- ``goal``: episodes end at the goal, a collision or the step limit (the world's test starts
  by default). Success, collision and timeout rates, mean steps, mean clearance.
- ``wander``: goal-free runs of a fixed length from seeded random starts; reaching the goal
  region does not end a run, only a collision does. Collision rate, steps survived, distance
  travelled, mean clearance, and the share of corridor steps spent in the middle band.

Per step the compiled loop records the pose, the clearance of the robot centre to the true
walls, the distance travelled and the middle-band state ([choice], :func:`band_state`).
All randomness comes from Generators seeded by ``EvalConfig.seed``: same seed, same numbers.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

from rlpr.episodes import ReprParams, sense_key
from rlpr.policy import RLPR_ONLY_KIND, Policy, load_policy, load_transferred
from rlpr.qlambda import greedy, q_values
from rlpr.qtable import QTable, find, new_table
from rlpr.regions import DEFAULT_NEAR_DEPTH, TAU_PRIME_MODES, TauPrime, num_bits
from rlpr.transfer import TransferredPolicy
from sim.arrays import WorldArrays, world_arrays
from sim.config import COLLISION, GOAL, RUNNING, STATUS_NAMES, TIMEOUT, SimConfig, SimParams
from sim.kernels.geometry import ray_cast
from sim.kernels.robot import clearance, random_start
from sim.kernels.sensing import SensorBuffers, advance, draw_episode_holes, make_buffers
from sim.world import World

Mode = Literal["goal", "wander"]
PolicyKind = Literal["tabular", "grlpr", "rlpr-only"]
NOT_IN_CORRIDOR, OFF_CENTRE, MIDDLE_BAND = -1, 0, 1


class EvalConfig(BaseModel):
    """One evaluation: how many runs of which kind, from where, how long, which seed."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    mode: Mode = Field(
        "goal", description="'goal': episodes end at the goal; 'wander': goal-free runs.")
    runs: int = Field(32, ge=1, le=100_000, description="Number of runs (test starts cycle).")
    steps: int | None = Field(
        None, ge=1, le=100_000,
        description="goal: the step limit (default the simulator's step_limit: the one the "
        "policy was trained with); wander: the run length (default 1000).")
    starts: Literal["test", "random"] | None = Field(
        None, description="The world's fixed test starts or seeded random collision-free "
        "starts (default: for goal the test starts, random ones in a world without any; "
        "random for wander).")
    seed: int = Field(0, ge=0, description="Seed of the start poses and of the runs' Generator.")
    start_clearance: float = Field(
        0.6, gt=0, le=10,
        description="[choice] Random starts keep this far from every wall, m. The robot cannot "
        "turn in place: a 90-degree turn carries it ~0.3 m forward, so a start closer than "
        "robot radius + 0.3 m facing a wall is doomed whatever the policy does.")
    band_ratio: float = Field(
        1.0 / 3.0, gt=0, lt=1,
        description="[choice] Middle band: |L - R| < band_ratio (L + R), L and R the clearances "
        "at +-90 deg to the heading (1/3: the middle third of the cross-section).")
    side_range: float = Field(
        4.0, gt=0, le=100,
        description="[choice] Range of the two side rays, m; no wall within it on a side means "
        "'not in a corridor'.")

    def max_steps(self, sim: SimConfig) -> int:
        """The runs' length: ``steps``, else 1000 (wander) or ``sim``'s step limit (goal)."""
        if self.steps is not None:
            return self.steps
        return 1000 if self.mode == "wander" else sim.step_limit

    def start_kind(self, world: World) -> Literal["test", "random"]:
        if self.starts is not None:
            return self.starts
        if self.mode == "wander" or not world.test_starts:
            return "random"
        return "test"


class EvalParams(NamedTuple):
    """:class:`EvalConfig` as the compiled loop sees it."""

    wander: bool  # the goal does not end a run; only a collision or max_steps does
    max_steps: int
    band_ratio: float
    side_range: float


class RunRecord(NamedTuple):
    """Per-step records of ``runs`` runs; index k is the pose after k steps (0 = start)."""

    poses: np.ndarray  # (runs, max_steps + 1, 3) float64
    clearance: np.ndarray  # (runs, max_steps + 1) float64, robot centre to the nearest true wall
    travelled: np.ndarray  # (runs, max_steps + 1) float64, path length so far, m
    band: np.ndarray  # (runs, max_steps + 1) int8: NOT_IN_CORRIDOR, OFF_CENTRE, MIDDLE_BAND
    steps: np.ndarray  # (runs,) int64 steps taken (a colliding step included)
    status: np.ndarray  # (runs,) int64 sim.config GOAL, COLLISION or TIMEOUT (wander: survived)


def new_record(runs: int, max_steps: int) -> RunRecord:
    size = (runs, max_steps + 1)
    return RunRecord(np.zeros((*size, 3)), np.zeros(size), np.zeros(size),
                     np.full(size, NOT_IN_CORRIDOR, np.int8), np.zeros(runs, np.int64),
                     np.zeros(runs, np.int64))


# --- the compiled loop ------------------------------------------------------------------------


@njit(cache=True)
def band_state(pose: np.ndarray, walls: np.ndarray, candidates: np.ndarray,
               ep: EvalParams) -> int:
    """[choice] Middle band of a corridor, from two rays at +-90 deg against the true walls.

    With L, R the distances to the first wall left and right of the heading: NOT_IN_CORRIDOR
    if either ray meets no wall within ``side_range``; MIDDLE_BAND if |L - R| < ratio (L + R)
    (ratio 1/3: the robot is in the middle third of the cross-section L + R); else OFF_CENTRE.
    """
    c, s = math.cos(pose[2]), math.sin(pose[2])
    n = candidates.shape[0]
    left_wall, left = ray_cast(pose[0], pose[1], -s, c, ep.side_range, walls, candidates, n)
    right_wall, right = ray_cast(pose[0], pose[1], s, -c, ep.side_range, walls, candidates, n)
    if left_wall < 0 or right_wall < 0:
        return NOT_IN_CORRIDOR
    return MIDDLE_BAND if abs(left - right) < ep.band_ratio * (left + right) else OFF_CENTRE


@njit(cache=True)
def _record_pose(rec: RunRecord, run: int, k: int, pose: np.ndarray, travelled: float,
                 walls: np.ndarray, candidates: np.ndarray, ep: EvalParams) -> None:
    rec.poses[run, k, :] = pose
    rec.clearance[run, k] = clearance(pose[0], pose[1], walls)
    rec.travelled[run, k] = travelled
    rec.band[run, k] = band_state(pose, walls, candidates, ep)


@njit(cache=True)
def _after_step(status: int, steps: int, ep: EvalParams) -> int:
    """The run's status after ``steps`` steps: wander ignores the goal; max_steps ends it."""
    if ep.wander and status in (GOAL, TIMEOUT):
        status = RUNNING
    if status == RUNNING and steps >= ep.max_steps:
        status = TIMEOUT
    return status


@njit(cache=True)
def evaluation_episodes(
    world: WorldArrays, params: SimParams, rp: ReprParams, grlpr: bool, ep: EvalParams,
    rng: np.random.Generator, buf: SensorBuffers, table: QTable, starts: np.ndarray,
    rec: RunRecord,
) -> int:
    """Greedy runs from ``starts`` (cycled), recording every pose; returns the steps taken.

    The random draws are those of ``rlpr.episodes.greedy_episodes`` with fixed starts (the
    records draw nothing), so goal mode with ``params.step_limit == ep.max_steps`` gives the
    same statuses and steps as a training test block.
    """
    key = np.zeros(table.keys.shape[1], np.int32)
    q = np.zeros(table.values.shape[1])
    pose = np.zeros(3)
    candidates = np.arange(world.walls.shape[0])
    total = 0
    for run in range(rec.status.shape[0]):
        pose[:] = starts[run % starts.shape[0]]
        draw_episode_holes(world.walls, params, rng, buf)
        travelled = 0.0
        _record_pose(rec, run, 0, pose, travelled, world.walls, candidates, ep)
        steps, status = 0, RUNNING
        while status == RUNNING:
            code = sense_key(pose, world, params, rp, rng, buf, key)
            q_values(table, find(table, key), code, grlpr, q)
            action = greedy(q, rng)
            x0, y0 = pose[0], pose[1]
            _, status = advance(pose, action, steps, world.walls, world.goal, params, rng)
            steps += 1
            status = _after_step(status, steps, ep)
            if status != COLLISION:
                travelled += math.hypot(pose[0] - x0, pose[1] - y0)
            _record_pose(rec, run, steps, pose, travelled, world.walls, candidates, ep)
        rec.steps[run] = steps
        rec.status[run] = status
        total += steps
    return total


# --- loading any policy -----------------------------------------------------------------------


class LoadedPolicy(NamedTuple):
    """A policy of any kind, ready for the compiled lookup."""

    table: QTable
    grlpr: bool
    variant: str
    kind: PolicyKind

    @classmethod
    def from_learned(cls, policy: Policy) -> LoadedPolicy:
        """A tabular or GRLPR policy (``policy.npz``, or a training run's table)."""
        return cls(policy.table, policy.grlpr, policy.variant,
                   "grlpr" if policy.grlpr else "tabular")

    @classmethod
    def from_transferred(cls, transferred: TransferredPolicy, variant: str = "eq1",
                         num_rays: int = SimConfig().num_rays) -> LoadedPolicy:
        """A policy over psi_r alone: an empty table whose ``init`` is Q'(o', a)."""
        table = new_table(num_rays + 1, transferred.num_actions, transferred.num_codes, rows=16)
        table.init[:] = transferred.q  # every observation is unseen: Q = Q'(psi_r, a)
        return cls(table, False, variant, "rlpr-only")


def load_any_policy(path: str | Path) -> LoadedPolicy:
    """Read a ``policy.npz`` (tabular or GRLPR) or an rlpr-only file; ValueError if broken."""
    return load_any_policy_with_meta(path)[0]


def load_any_policy_with_meta(path: str | Path) -> tuple[LoadedPolicy, dict[str, Any]]:
    """:func:`load_any_policy` and the file's ``meta``.

    Raises ``ValueError`` with one line naming the file and the problem (missing, not an npz
    policy, malformed arrays, a variant whose psi_r size does not match the arrays).
    """
    source = str(path)
    _check_npz_file(Path(path), source)
    if _is_rlpr_only(Path(path), source):
        transferred, meta = load_transferred(path)
        loaded = LoadedPolicy.from_transferred(transferred, _variant(meta, source),
                                               int(meta.get("num_rays", SimConfig().num_rays)))
    else:
        try:
            policy = load_policy(Path(path))
        except ValueError as error:  # not every message of load_policy names the file
            text = str(error).splitlines()[0] if str(error) else "not a policy file"
            raise ValueError(text if text.startswith(source) else f"{source}: {text}") from None
        meta = policy.meta
        if not isinstance(meta, dict):
            raise ValueError(f"{source}: key 'meta': expected a JSON object")
        _variant(meta, source)  # ValueError naming the file unless 'eq1' or 'split'
        loaded = LoadedPolicy.from_learned(policy)
    variant = loaded.variant
    expected = 1 << num_bits(variant)  # type: ignore[arg-type]
    if loaded.table.init.shape[0] != expected:
        raise ValueError(f"{source}: variant {variant!r} has {expected} psi_r codes, the file's "
                         f"arrays have {loaded.table.init.shape[0]}")
    return loaded, meta


def _check_npz_file(path: Path, source: str) -> None:
    """An existing zip archive (what ``np.savez`` writes), before numpy guesses at it."""
    if path.is_dir():
        raise ValueError(f"{source}: is a folder, expected a policy file (e.g. DIR/policy.npz)")
    if not path.is_file():
        raise ValueError(f"{source}: no such policy file")
    try:
        with path.open("rb") as handle:
            magic = handle.read(4)
    except OSError as error:
        raise ValueError(f"{source}: cannot read it ({error.strerror})") from None
    if magic != b"PK\x03\x04":
        found = "an empty file" if not magic else f"a file starting with {magic!r}"
        raise ValueError(f"{source}: expected an npz policy file (a zip archive), found {found}")


def _is_rlpr_only(path: Path, source: str) -> bool:
    try:
        with np.load(path, allow_pickle=False) as data:
            if not isinstance(data, np.lib.npyio.NpzFile):
                raise ValueError(f"{source}: expected an npz policy file, got a single .npy array")
            if "meta" not in data.files or "q_rlpr" not in data.files:
                return False
            meta = json.loads(str(data["meta"]))
    except (OSError, EOFError, ValueError, zipfile.BadZipFile) as error:
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ValueError(f"{source}: not a readable policy file ({first})") from None
    return isinstance(meta, dict) and meta.get("kind") == RLPR_ONLY_KIND


def _variant(meta: dict[str, Any], source: str) -> str:
    variant = meta.get("variant", "eq1")
    if variant not in ("eq1", "split"):
        raise ValueError(f"{source}: meta 'variant': expected 'eq1' or 'split', got {variant!r}")
    return str(variant)


def near_depth_of(meta: dict[str, Any]) -> float:
    """The near-region depth the policy was trained with (default 0.5 m)."""
    train = meta.get("train_config") or {}
    return float(meta.get("near_depth", train.get("near_depth", DEFAULT_NEAR_DEPTH)))


# --- running and summarising ------------------------------------------------------------------


@dataclass(frozen=True)
class Evaluation:
    """The records of one evaluation and its summary numbers."""

    config: EvalConfig
    record: RunRecord

    def valid(self) -> np.ndarray:
        """(runs, max_steps + 1) bool: poses the robot held without touching a wall."""
        last = self.record.steps - (self.record.status == COLLISION)
        return np.arange(self.record.poses.shape[1])[None, :] <= last[:, None]

    def run_poses(self, run: int) -> np.ndarray:
        """(steps + 1, 3) poses of one run, the collision pose (if any) last."""
        return self.record.poses[run, : self.record.steps[run] + 1]

    def status_names(self) -> list[str]:
        names = [STATUS_NAMES[s] for s in self.record.status]
        return ["survived" if n == "timeout" and self.config.mode == "wander" else n
                for n in names]

    def summary(self) -> dict[str, Any]:
        """The metrics of ``docs/evaluation.md`` (rates over runs, clearance over poses)."""
        rec, valid = self.record, self.valid()
        band = rec.band[valid]
        corridor = int(np.count_nonzero(band != NOT_IN_CORRIDOR))
        distance = rec.travelled[np.arange(rec.steps.shape[0]), rec.steps]
        result: dict[str, Any] = {"mode": self.config.mode, "runs": int(rec.status.shape[0])}
        if self.config.mode == "goal":
            result["success_rate"] = float(np.mean(rec.status == GOAL))
        result["collision_rate"] = float(np.mean(rec.status == COLLISION))
        total = float(distance.sum())  # every run ends at its first collision
        result["collisions_per_100m"] = (
            100.0 * float(np.count_nonzero(rec.status == COLLISION)) / total if total else 0.0)
        if self.config.mode == "goal":
            result["timeout_rate"] = float(np.mean(rec.status == TIMEOUT))
        result.update(
            mean_steps=float(np.mean(rec.steps)),
            mean_distance=float(np.mean(distance)),
            mean_clearance=float(np.mean(rec.clearance[valid])),
            min_clearance=float(np.min(rec.clearance[valid])),
            middle_band_share=float(np.count_nonzero(band == MIDDLE_BAND) / corridor)
            if corridor else 0.0,
            corridor_share=float(corridor / band.shape[0]),
        )
        return result


def start_poses(world: World, sim: SimConfig, config: EvalConfig) -> np.ndarray:
    """The world's test starts, or ``config.runs`` seeded random collision-free starts."""
    arrays = world_arrays(world)
    if config.start_kind(world) == "test":
        if arrays.test_starts.shape[0] == 0:
            raise ValueError(f"world {world.name!r} has no test starts; use random starts")
        return arrays.test_starts
    rng = np.random.default_rng([config.seed, 1])
    poses = np.zeros((config.runs, 3))
    for i in range(config.runs):
        if not random_start(rng, arrays.walls, arrays.start_vertices, arrays.start_offsets,
                            arrays.start_cdf, config.start_clearance, poses[i]):
            raise ValueError(
                f"world {world.name!r}: its start regions have no room for a random start "
                f"{config.start_clearance:g} m from every wall (EvalConfig.start_clearance)")
    return poses


def evaluate(policy: LoadedPolicy, world: World, sim: SimConfig, config: EvalConfig,
             near_depth: float = DEFAULT_NEAR_DEPTH, *,
             tau_prime: TauPrime = "piece") -> Evaluation:
    """Run ``config.runs`` greedy runs of ``policy`` in ``world`` under ``sim``'s noise.

    ``tau_prime``: ``"piece"`` is the paper's Eq. (1); ``"wall"`` is a what-if, **not the
    paper's**: the policy sees tau' by wall identity (``rlpr.regions.TauPrime``), so holes no
    longer turn its tau' bits off. It changes what the policy observes, nothing else (the
    same starts and simulator); with perfect lines both give the same runs.
    """
    if tau_prime not in TAU_PRIME_MODES:
        raise ValueError(f"tau_prime: expected one of {TAU_PRIME_MODES}, got {tau_prime!r}")
    table = policy.table
    if table.keys.shape[1] != sim.num_rays + 1:
        raise ValueError(f"the policy has {table.keys.shape[1] - 1} landmark scans, "
                         f"the simulator {sim.num_rays}")
    if table.values.shape[1] != sim.num_actions:
        raise ValueError(f"the policy has {table.values.shape[1]} actions, "
                         f"the simulator {sim.num_actions} (escape actions?)")
    steps = config.max_steps(sim)
    if config.mode == "goal":  # advance() then ends episodes at the same step limit
        sim = SimConfig.model_validate({**sim.model_dump(), "step_limit": steps})
    params = sim.kernel_params()
    arrays = world_arrays(world)
    rp = ReprParams(policy.variant == "split", sim.robot_radius, near_depth,
                    tau_by_wall=tau_prime == "wall")
    ep = EvalParams(config.mode == "wander", steps, config.band_ratio, config.side_range)
    record = new_record(config.runs, steps)
    evaluation_episodes(arrays, params, rp, policy.grlpr, ep, np.random.default_rng(config.seed),
                        make_buffers(arrays, params), table, start_poses(world, sim, config),
                        record)
    return Evaluation(config, record)
