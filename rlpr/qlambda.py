"""Watkins' Q(lambda) over RLPR observations, tabular or GRLPR, compiled with numba.

Watkins' Q(lambda) (Watkins 1989; Sutton & Barto 1998, Fig. 7.14) with epsilon-greedy
exploration: after each step every traced (observation, action) moves by
``alpha * delta * e``; traces decay by ``gamma * lambda`` after a greedy action and are cut
after an exploratory one. Traces are sparse: a short list of (row, psi_r, action, e), with
entries below ``trace_cutoff`` dropped.

GRLPR (Section 3.2): tile coding over the landmark part with one tile that holds the whole
landmark space. We realise it as two tilings whose values are summed ([choice]):
Q(o, a) = fine[(c, psi_r), a] + coarse[psi_r, a]; each tiling steps by alpha / 2, so one
update moves Q(o, a) by alpha * delta * e as in the tabular case.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

from rlpr.qtable import EMPTY, QTable


class LearnConfig(BaseModel):
    """Watkins' Q(lambda); the paper's values are the defaults."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    epsilon: float = Field(0.15, ge=0, le=1, description="[paper] Exploration rate of the epsilon-greedy policy.")
    alpha: float = Field(0.05, gt=0, le=1, description="[paper] Step size.")
    gamma: float = Field(0.98, ge=0, le=1, description="[paper] Discount factor.")
    lam: float = Field(0.9, ge=0, le=1, description="[paper] Trace decay lambda.")
    grlpr: bool = Field(False, description="[paper] GRLPR: generalise over the landmark part with a tile holding the whole landmark space.")
    accumulating: bool = Field(False, description="Accumulating instead of replacing traces.")
    trace_cutoff: float = Field(1e-3, ge=0, lt=1, description="[choice] Traces below this are dropped (sparse traces).")
    max_traces: int = Field(512, ge=8, le=65536, description="[choice] Capacity of the trace list; the oldest entries are dropped beyond it.")

    def kernel_params(self) -> LearnParams:
        return LearnParams(self.epsilon, self.alpha, self.gamma, self.lam, self.grlpr,
                           self.accumulating, self.trace_cutoff)


class LearnParams(NamedTuple):
    epsilon: float
    alpha: float
    gamma: float
    lam: float
    grlpr: bool
    accumulating: bool
    trace_cutoff: float


class Traces(NamedTuple):
    row: np.ndarray  # (T,) int64
    code: np.ndarray  # (T,) int64
    action: np.ndarray  # (T,) int64
    value: np.ndarray  # (T,) float64
    length: np.ndarray  # (1,) int64


def new_traces(capacity: int) -> Traces:
    return Traces(np.zeros(capacity, np.int64), np.zeros(capacity, np.int64),
                  np.zeros(capacity, np.int64), np.zeros(capacity, np.float64),
                  np.zeros(1, np.int64))


@njit(cache=True)
def q_values(table: QTable, row: int, code: int, grlpr: bool, out: np.ndarray) -> None:
    """Q(o, .) of the observation in ``row`` (or, for an unseen one, EMPTY: its initial value)."""
    for a in range(out.shape[0]):
        value = table.init[code, a] if row == EMPTY else table.values[row, a]
        if grlpr:
            value += table.coarse[code, a]
        out[a] = value


@njit(cache=True)
def greedy(q: np.ndarray, rng: np.random.Generator) -> int:
    """An action of highest value; ties broken uniformly (one draw only when there is a tie)."""
    best = q[0]
    ties = 1
    for a in range(1, q.shape[0]):
        if q[a] > best:
            best = q[a]
            ties = 1
        elif q[a] == best:
            ties += 1
    pick = 0 if ties == 1 else int(rng.integers(0, ties))
    for a in range(q.shape[0]):
        if q[a] == best:
            if pick == 0:
                return a
            pick -= 1
    return 0


@njit(cache=True)
def epsilon_greedy(q: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
    """One uniform draw decides; exploring draws the action uniformly."""
    if rng.random() < epsilon:
        return int(rng.integers(0, q.shape[0]))
    return greedy(q, rng)


@njit(cache=True)
def is_greedy(q: np.ndarray, action: int) -> bool:
    return q[action] >= q.max()


@njit(cache=True)
def mark_trace(traces: Traces, row: int, code: int, action: int, accumulating: bool) -> None:
    """e(o, a) = 1 (replacing) or e(o, a) += 1 (accumulating)."""
    n = traces.length[0]
    for k in range(n):
        if traces.row[k] == row and traces.action[k] == action:
            traces.value[k] = traces.value[k] + 1.0 if accumulating else 1.0
            return
    if n == traces.row.shape[0]:  # full: drop the oldest (smallest) entry
        for k in range(1, n):
            traces.row[k - 1] = traces.row[k]
            traces.code[k - 1] = traces.code[k]
            traces.action[k - 1] = traces.action[k]
            traces.value[k - 1] = traces.value[k]
        n -= 1
    traces.row[n] = row
    traces.code[n] = code
    traces.action[n] = action
    traces.value[n] = 1.0
    traces.length[0] = n + 1


@njit(cache=True)
def apply_td(table: QTable, traces: Traces, delta: float, lp: LearnParams) -> None:
    """Move every traced value by alpha * delta * e (split between the two GRLPR tilings)."""
    step = lp.alpha * delta * (0.5 if lp.grlpr else 1.0)
    for k in range(traces.length[0]):
        change = step * traces.value[k]
        table.values[traces.row[k], traces.action[k]] += change
        if lp.grlpr:
            table.coarse[traces.code[k], traces.action[k]] += change


@njit(cache=True)
def decay_traces(traces: Traces, factor: float, cutoff: float) -> None:
    kept = 0
    for k in range(traces.length[0]):
        value = traces.value[k] * factor
        if value >= cutoff:
            traces.row[kept] = traces.row[k]
            traces.code[kept] = traces.code[k]
            traces.action[kept] = traces.action[k]
            traces.value[kept] = value
            kept += 1
    traces.length[0] = kept


@njit(cache=True)
def td_error(reward: float, q_now: float, q_next: np.ndarray,
             terminal: bool, gamma: float) -> float:
    """Watkins: bootstrap from the greedy value of the next observation (0 at a terminal)."""
    if terminal:
        return reward - q_now
    return reward + gamma * q_next.max() - q_now
