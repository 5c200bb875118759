"""The plain, obviously-right twins of ``rlpr``'s compiled code, used by tests.

Two twins, each sharing as little as it can with what it checks:

* :func:`reference_rlpr_code`, the slow twin of ``rlpr/kernels.py``: psi_r with shapely (and
  :func:`reference_rlpr_code_by_wall`, the twin of the what-if ``rlpr_code_by_wall``);
* :func:`reference_learn` and :func:`reference_greedy` over a :class:`ReferenceTable`, the
  plain-Python twin of the compiled learner (:mod:`rlpr.episodes`).

**psi_r.** Builds shapely polygons from the region data of ``rlpr/regions.py`` and applies the
paper's definitions literally, one segment at a time:

* tau(i): some segment intersects region i;
* tau'(i): some single segment intersects both R(i+1) and R(i).

It shares no geometry code with the kernel (which tests boundary rays and clips against
boxes). The unbounded regions R1..R8 are cut far enough out that every segment fits inside.

**The learner.** Watkins' Q(lambda) written top to bottom as in Sutton & Barto (1998),
Fig. 7.14, over Python dicts, in the feature form of linear function approximation: Q(o, a) is
the sum of the weights of the features active in (o, a): the fine feature (psi, a), and for
GRLPR the coarse feature (psi_r, a). Eligibility traces belong to features, so replacing traces
set a coarse feature's trace to 1 however many observations with that psi_r were visited. It
shares only the simulator (``sim.kernels``: starts, sensing, motion) and
``rlpr.kernels.rlpr_code`` with the fast learner, so a test comparing the two checks the
learner, not the simulator.

Random draws come from one numpy Generator in the order fixed by :mod:`rlpr.episodes` (numba's
``random()``, ``integers()`` and ``standard_normal()`` streams equal numpy's): at a reset the
start pose, the episode's holes and the first observation, then the first action; at every step
the motion, the next observation (unless the step ended at the goal or in a wall), then the next
action (only if the episode goes on). Greedy choices draw once, and only to break a tie.

The arithmetic is written in the kernel's order (``step = alpha * delta * share`` and then
``step * e``) so that both produce the same floats: a tie between two actions resolved
differently by one rounding would send the two runs apart for good.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import LineString, MultiLineString, Polygon
from shapely.geometry.base import BaseGeometry

from rlpr.episodes import ReprParams
from rlpr.kernels import rlpr_code
from rlpr.qlambda import LearnParams
from rlpr.qtable import QTable
from rlpr.regions import NEAR, RegionConfig, Variant, regions, tau_prime_pairs
from sim.arrays import WorldArrays
from sim.config import COLLISION, GOAL, RUNNING, SimParams
from sim.kernels.robot import random_start
from sim.kernels.sensing import SensorBuffers, advance, draw_episode_holes, observe

# --- psi_r with shapely (the twin of rlpr/kernels.py) -----------------------------------------


def _region_polygons(variant: Variant, config: RegionConfig) -> dict[str, Polygon]:
    return {reg.name: Polygon(reg.vertices) for reg in regions(variant, config)}


def _as_segments(lines: np.ndarray | Iterable[Sequence[float]]) -> list[tuple[float, ...]]:
    return [tuple(float(v) for v in row) for row in lines]


def _psi_r_of_shapes(shapes: Sequence[BaseGeometry], segments: list[tuple[float, ...]],
                     variant: Variant, config: RegionConfig | None) -> int:
    """psi_r where each shape (a segment, or all pieces of one wall) counts as one line: tau(i)
    if some shape intersects region i, tau'(i) if one shape intersects both R(i+1) and R(i)."""
    config = config or RegionConfig()
    reach = max((abs(v) for seg in segments for v in seg), default=0.0)
    if reach >= config.outer_extent:  # the kernel's R1..R8 are unbounded
        config = config.model_copy(update={"outer_extent": 2.0 * reach + 1.0})
    polys = _region_polygons(variant, config)
    pairs = tau_prime_pairs(variant)
    code = 0
    for shape in shapes:
        touched = {name for name, poly in polys.items() if shape.intersects(poly)}
        for k, (outer, inner) in enumerate(pairs):
            if outer in touched and inner in touched:
                code |= 1 << k
        for j, name in enumerate(NEAR):
            if name in touched:
                code |= 1 << (len(pairs) + j)
    return code


def reference_rlpr_code(
    lines: np.ndarray | Iterable[Sequence[float]],
    variant: Variant = "eq1",
    config: RegionConfig | None = None,
) -> int:
    """psi_r of the segments ``lines`` (rows ``(x0, y0, x1, y1)``, robot frame, all valid)."""
    segments = _as_segments(lines)
    shapes = [LineString([(x0, y0), (x1, y1)]) for x0, y0, x1, y1 in segments]
    return _psi_r_of_shapes(shapes, segments, variant, config)


def reference_rlpr_code_by_wall(
    lines: np.ndarray | Iterable[Sequence[float]],
    line_ids: Sequence[int] | np.ndarray,
    variant: Variant = "eq1",
    config: RegionConfig | None = None,
) -> int:
    """The what-if's psi_r (not the paper's; ``rlpr.regions.TauPrime`` ``"wall"``), literally:
    tau(i): some segment intersects region i; tau'(i): the segments of one wall (equal
    ``line_ids``), taken together, intersect both R(i+1) and R(i)."""
    segments = _as_segments(lines)
    walls: dict[int, list[LineString]] = {}
    for wall, (x0, y0, x1, y1) in zip(line_ids, segments, strict=True):
        walls.setdefault(int(wall), []).append(LineString([(x0, y0), (x1, y1)]))
    shapes = [MultiLineString(pieces) for pieces in walls.values()]
    return _psi_r_of_shapes(shapes, segments, variant, config)


# --- the learner (the twin of rlpr/episodes.py) -----------------------------------------------

ObsKey = tuple[int, ...]  # (c1, ..., c7, psi_r)
Feature = tuple[str, ObsKey | int, int]  # ("fine", psi, a) or ("coarse", psi_r, a)


@dataclass
class ReferenceTable:
    """Q over observations as dicts. Q(o, a) = fine[o][a] (+ coarse[psi_r(o)][a] for GRLPR).

    ``fine`` holds every observation the learner has seen, in the order it first saw them;
    a new one starts at ``init[psi_r]``. ``coarse`` holds the psi_r codes with a coarse value
    (missing codes are 0, as in a fresh :class:`~rlpr.qtable.QTable`).
    """

    num_actions: int
    grlpr: bool
    init: np.ndarray  # (num_codes, num_actions)
    fine: dict[ObsKey, list[float]] = field(default_factory=dict)
    coarse: dict[int, list[float]] = field(default_factory=dict)

    @classmethod
    def from_qtable(cls, table: QTable, grlpr: bool) -> ReferenceTable:
        """A dict copy of a compiled table (so both learners can start from a trained one)."""
        ref = cls(table.values.shape[1], grlpr, table.init.copy())
        for row in range(table.num_rows):
            key = tuple(int(v) for v in table.keys[row])
            ref.fine[key] = [float(v) for v in table.values[row]]
        for code in np.flatnonzero(np.any(table.coarse != 0.0, axis=1)):
            ref.coarse[int(code)] = [float(v) for v in table.coarse[code]]
        return ref

    def _fine_or_init(self, key: ObsKey) -> list[float]:
        row = self.fine.get(key)
        return row if row is not None else [float(v) for v in self.init[key[-1]]]

    def _coarse(self, code: int) -> list[float]:
        return self.coarse.setdefault(code, [0.0] * self.num_actions)

    def values(self, key: ObsKey) -> list[float]:
        """Q(o, .) without remembering o (test runs)."""
        fine = self._fine_or_init(key)
        if not self.grlpr:
            return list(fine)
        coarse = self.coarse.get(key[-1], [0.0] * self.num_actions)
        return [f + c for f, c in zip(fine, coarse, strict=True)]

    def visit(self, key: ObsKey) -> list[float]:
        """Q(o, .), adding o to the table (with its initial values) if it is new."""
        if key not in self.fine:
            self.fine[key] = self._fine_or_init(key)
        return self.values(key)

    def features(self, key: ObsKey, action: int) -> list[Feature]:
        """The binary features active in (o, a)."""
        active: list[Feature] = [("fine", key, action)]
        if self.grlpr:
            active.append(("coarse", key[-1], action))
        return active

    def add(self, feature: Feature, change: float) -> None:
        """Move the weight of one feature by ``change``."""
        tiling, where, action = feature
        if tiling == "fine":
            assert isinstance(where, tuple)
            self.fine[where][action] += change
        else:
            assert isinstance(where, int)
            self._coarse(where)[action] += change


@dataclass
class EpisodeResult:
    status: int  # sim.config GOAL, COLLISION or TIMEOUT
    steps: int
    reward: float  # undiscounted return


@dataclass
class _Robot:
    """The simulator pieces the twin uses, and its one Generator."""

    world: WorldArrays
    params: SimParams
    rp: ReprParams
    rng: np.random.Generator
    buf: SensorBuffers
    pose: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def start(self, episode: int, starts: np.ndarray) -> None:
        """Episode ``episode`` starts at ``starts`` (cycled) or at a random free pose."""
        w, p = self.world, self.params
        if starts.shape[0] > 0:
            self.pose[:] = starts[episode % starts.shape[0]]
        else:
            random_start(self.rng, w.walls, w.start_vertices, w.start_offsets, w.start_cdf,
                         p.robot_radius + p.start_clearance, self.pose)
        draw_episode_holes(w.walls, p, self.rng, self.buf)

    def sense(self) -> ObsKey:
        """psi = (c1..c7, psi_r) at the current pose."""
        n_lines = observe(self.pose, self.world.walls, self.world.landmarks, self.params,
                          self.rng, self.buf)
        code = rlpr_code(self.buf.lines, n_lines, self.rp.split, self.rp.box_half_size,
                         self.rp.near_depth)
        return (*(int(c) for c in self.buf.landmarks), int(code))

    def act(self, action: int, steps_taken: int) -> tuple[float, int]:
        return advance(self.pose, action, steps_taken, self.world.walls, self.world.goal,
                       self.params, self.rng)


def greedy_action(q: list[float], rng: np.random.Generator) -> int:
    """argmax_a Q; a tie is broken uniformly among the best actions (one draw)."""
    best = max(q)
    ties = [a for a, value in enumerate(q) if value == best]
    if len(ties) == 1:
        return ties[0]
    return ties[int(rng.integers(0, len(ties)))]


def epsilon_greedy_action(q: list[float], epsilon: float, rng: np.random.Generator) -> int:
    """With probability epsilon a uniformly random action, else a greedy one."""
    if rng.random() < epsilon:
        return int(rng.integers(0, len(q)))
    return greedy_action(q, rng)


def _mark(traces: dict[Feature, float], feature: Feature, accumulating: bool,
          max_traces: int) -> None:
    """e <- e + 1 (accumulating) or 1 (replacing); a full tiling drops its weakest trace."""
    if feature in traces:
        traces[feature] = traces[feature] + 1.0 if accumulating else 1.0
        return
    same_tiling = [f for f in traces if f[0] == feature[0]]
    if len(same_tiling) == max_traces:
        weakest = min(same_tiling, key=lambda f: traces[f])  # the first of equals
        del traces[weakest]
    traces[feature] = 1.0


def reference_learn(
    world: WorldArrays, params: SimParams, rp: ReprParams, lp: LearnParams,
    rng: np.random.Generator, buf: SensorBuffers, table: ReferenceTable, episodes: int,
    max_traces: int, starts: np.ndarray | None = None,
) -> list[EpisodeResult]:
    """Train ``episodes`` episodes of Watkins' Q(lambda) (S&B Fig. 7.14), updating ``table``."""
    robot = _Robot(world, params, rp, rng, buf)
    fixed = np.zeros((0, 3)) if starts is None else starts
    share = lp.tiling_share  # GRLPR: each of the two tilings takes its share of the step
    results = []
    for episode in range(episodes):
        # Initialise s, a
        robot.start(episode, fixed)
        s = robot.sense()
        a = epsilon_greedy_action(table.visit(s), lp.epsilon, rng)
        traces: dict[Feature, float] = {}
        steps, ret = 0, 0.0
        while True:  # Repeat (for each step of the episode)
            # Take action a, observe r, s'
            r, status = robot.act(a, steps)
            steps += 1
            ret += r
            terminal = status in (GOAL, COLLISION)  # a timeout still bootstraps from s'
            s_next: ObsKey = ()
            a_next = 0
            q_next: list[float] = []
            if not terminal:
                s_next = robot.sense()
                q_next = table.visit(s_next)
                if status == RUNNING:
                    # Choose a' from s' using the policy derived from Q (epsilon-greedy)
                    a_next = epsilon_greedy_action(q_next, lp.epsilon, rng)
            # a* <- argmax_b Q(s', b);  delta <- r + gamma Q(s', a*) - Q(s, a)
            q_s = table.values(s)
            delta = r - q_s[a] if terminal else r + lp.gamma * max(q_next) - q_s[a]
            # e(f) <- 1 (replacing) or e(f) + 1 (accumulating), for the features f of (s, a)
            for feature in table.features(s, a):
                _mark(traces, feature, lp.accumulating, max_traces)
            # For all features f: w(f) <- w(f) + alpha delta e(f)
            step = lp.alpha * delta * share
            for feature, e in traces.items():
                table.add(feature, step * e)
            if status != RUNNING:
                break
            # If a' = a*: e(s, a) <- gamma lambda e(s, a), else e(s, a) <- 0
            if q_next[a_next] >= max(q_next):
                decayed = {k: e * (lp.gamma * lp.lam) for k, e in traces.items()}
                traces = {k: e for k, e in decayed.items() if e >= lp.trace_cutoff}
            else:
                traces = {}
            # s <- s'; a <- a'
            s, a = s_next, a_next
        results.append(EpisodeResult(int(status), steps, ret))
    return results


def reference_greedy(
    world: WorldArrays, params: SimParams, rp: ReprParams, rng: np.random.Generator,
    buf: SensorBuffers, table: ReferenceTable, starts: np.ndarray,
) -> list[EpisodeResult]:
    """Test runs from ``starts``: greedy, no learning, ``table`` unchanged."""
    robot = _Robot(world, params, rp, rng, buf)
    results = []
    for episode in range(starts.shape[0]):
        robot.start(episode, starts)
        steps, ret, status = 0, 0.0, RUNNING
        while status == RUNNING:
            a = greedy_action(table.values(robot.sense()), rng)
            r, status = robot.act(a, steps)
            steps += 1
            ret += r
        results.append(EpisodeResult(int(status), steps, ret))
    return results
