"""The teaching map: what the policy would do at every place of the world, for one heading.

A separate :class:`~sim.simulator.Simulator` (its own Generator, so the live run's random
stream is untouched) is put at the centre of every grid cell the robot fits in, facing
``heading``; its observation psi goes through the same Q-table lookup as the learner
(``rlpr.qtable.find`` + ``rlpr.qlambda.q_values``), giving the greedy action and max Q.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rlpr.episodes import observed_code
from rlpr.qlambda import q_values
from rlpr.qtable import find
from sim.simulator import Simulator

if TYPE_CHECKING:
    from app.web.session.learner import Learner

DEFAULT_CELL = 0.4  # m
MAX_CELLS = 4000


@dataclass(frozen=True)
class QMap:
    """Grid cells the robot fits in, with the policy's answer there."""

    heading: float  # rad, world frame
    cell: float  # m
    centres: np.ndarray  # (n, 2)
    greedy: np.ndarray  # (n,) int64 action of highest Q (first of ties)
    max_q: np.ndarray  # (n,) float64
    known: np.ndarray  # (n,) bool: the table has some value there (not all zero)


def grid_centres(bounds: np.ndarray, cell: float) -> np.ndarray:
    """Centres of the cells of a ``cell``-sized grid over ``bounds`` (xmin, ymin, xmax, ymax)."""
    xmin, ymin, xmax, ymax = (float(v) for v in bounds)
    xs = np.arange(xmin + cell / 2, xmax, cell)
    ys = np.arange(ymin + cell / 2, ymax, cell)
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()])


def compute_q_map(learner: Learner, heading: float, cell: float = DEFAULT_CELL) -> QMap:
    """The map for the learner's table, world and simulator config (session thread only)."""
    agent = learner.agent
    bounds = learner.world.arrays.bounds
    area = float((bounds[2] - bounds[0]) * (bounds[3] - bounds[1]))
    cell = max(cell, float(np.sqrt(area / MAX_CELLS)))
    config = agent.sim.config
    probe = Simulator(learner.world.world, config, seed=12345)
    rp, table, grlpr = agent.repr, agent.table, agent.learn.grlpr
    key = np.zeros(config.num_rays + 1, np.int32)
    q = np.zeros(config.num_actions)
    centres, greedy, max_q, known = [], [], [], []
    for x, y in grid_centres(bounds, cell):
        probe.reset((x, y, heading))
        if probe.clearance() <= config.robot_radius:
            continue
        b = probe.buffers
        code = observed_code(b, probe.params, rp, probe.num_lines)
        key[:-1] = b.landmarks
        key[-1] = code
        q_values(table, int(find(table, key)), code, grlpr, q)
        centres.append((x, y))
        greedy.append(int(np.argmax(q)))
        max_q.append(float(q.max()))
        known.append(bool(np.any(q != 0)))
    return QMap(heading=heading, cell=cell, centres=np.asarray(centres).reshape(-1, 2),
                greedy=np.asarray(greedy, np.int64), max_q=np.asarray(max_q, np.float64),
                known=np.asarray(known, bool))
