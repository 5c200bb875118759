"""Watkins' Q(lambda) over RLPR observations, tabular or GRLPR, compiled with numba.

Watkins' Q(lambda) (Watkins 1989; Sutton & Barto 1998, Fig. 7.14) with epsilon-greedy
exploration: after each step every traced feature moves by ``alpha * delta * e``; traces
decay by ``gamma * lambda`` after a greedy action and are cut after an exploratory one.
Traces are sparse: short lists of (feature, action, e), entries below ``trace_cutoff``
dropped.

GRLPR (Section 3.2): tile coding over the landmark part with one tile that holds the whole
landmark space. We realise it as two tilings whose values are summed ([choice]):
Q(o, a) = fine[(c, psi_r), a] + coarse[psi_r, a]. How the two share the step size alpha is a
[choice] (``grlpr_step``): each tiling steps by alpha / 2 ("split", Sutton & Barto's alpha /
number of tilings), so one update of a lone (o, a) moves Q(o, a) by alpha * delta * e as in
the tabular case; or each by alpha ("each"). Each
tiling has its own traces (linear function approximation with binary features): replacing
traces set the coarse tile's trace to 1, however many observations with that psi_r are traced.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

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
    grlpr_step: Literal["split", "each"] = Field("split", description="[choice; range split, each; calibrated 'split', first guess 'split'] How GRLPR's two tilings share alpha (the paper: 'tile coding' and alpha = 0.05): each steps by alpha / 2 ('split', so Q moves by alpha delta e as in the tabular case) or each by alpha ('each').")
    accumulating: bool = Field(False, description="Accumulating instead of replacing traces.")
    trace_cutoff: float = Field(1e-3, ge=0, lt=1, description="[choice, not calibrated: an implementation bound, far below the traces that matter (lambda gamma = 0.88 per step)] Traces below this are dropped (sparse traces).")
    max_traces: int = Field(512, ge=8, le=65536, description="[choice, not calibrated: an implementation bound, see trace_cutoff] Capacity of each trace list; beyond it the weakest entry is dropped.")

    def kernel_params(self) -> LearnParams:
        share = 1.0 if not self.grlpr or self.grlpr_step == "each" else 0.5
        return LearnParams(self.epsilon, self.alpha, self.gamma, self.lam, self.grlpr,
                           self.accumulating, self.trace_cutoff, share)


class LearnParams(NamedTuple):
    epsilon: float
    alpha: float
    gamma: float
    lam: float
    grlpr: bool
    accumulating: bool
    trace_cutoff: float
    tiling_share: float  # the share of alpha each tiling steps by (1 when tabular)


class Traces(NamedTuple):
    """Sparse eligibility traces, one list per tiling, in the order the entries were made.

    The fine list is keyed by (row, action): in a tabular learner that is (o, a). The coarse
    list (GRLPR) is keyed by (psi_r, action): one feature shared by every observation with
    that psi_r, so replacing its trace sets it to 1 however many such observations are traced.
    """

    row: np.ndarray  # (T,) int64 fine tiling: the observation's row
    action: np.ndarray  # (T,) int64
    value: np.ndarray  # (T,) float64
    length: np.ndarray  # (1,) int64 entries in use
    coarse_code: np.ndarray  # (T,) int64 coarse tiling: psi_r
    coarse_action: np.ndarray  # (T,) int64
    coarse_value: np.ndarray  # (T,) float64
    coarse_length: np.ndarray  # (1,) int64


def new_traces(capacity: int) -> Traces:
    def ints() -> np.ndarray:
        return np.zeros(capacity, np.int64)

    return Traces(ints(), ints(), np.zeros(capacity), np.zeros(1, np.int64),
                  ints(), ints(), np.zeros(capacity), np.zeros(1, np.int64))


@njit(cache=True, inline="always")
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


def choose(q: np.ndarray, epsilon: float | None, rng: np.random.Generator) -> int:
    """:func:`epsilon_greedy` (:func:`greedy` when ``epsilon`` is None) for a caller in
    Python, one step at a time: the same draws from ``rng`` and the same action, without
    numba's ~50 µs of handling a ``Generator`` argument on every call."""
    values = q.tolist()
    if epsilon is not None and rng.random() < epsilon:
        return int(rng.integers(0, len(values)))
    best, ties = values[0], 1  # greedy's scan, step for step (NaN included)
    for value in values[1:]:
        if value > best:
            best, ties = value, 1
        elif value == best:
            ties += 1
    pick = 0 if ties == 1 else int(rng.integers(0, ties))
    for a, value in enumerate(values):
        if value == best:
            if pick == 0:
                return a
            pick -= 1
    return 0


@njit(cache=True)
def is_greedy(q: np.ndarray, action: int) -> bool:
    return q[action] >= q.max()


@njit(cache=True, inline="always")
def _mark(keys: np.ndarray, actions: np.ndarray, values: np.ndarray, length: np.ndarray,
          key: int, action: int, accumulating: bool) -> None:
    """e(key, a) = 1 (replacing) or += 1 (accumulating); a full list drops its weakest entry."""
    n = length[0]
    for k in range(n):
        if keys[k] == key and actions[k] == action:
            values[k] = values[k] + 1.0 if accumulating else 1.0
            return
    if n == keys.shape[0]:
        weakest = 0
        for k in range(1, n):
            if values[k] < values[weakest]:
                weakest = k
        for k in range(weakest + 1, n):
            keys[k - 1] = keys[k]
            actions[k - 1] = actions[k]
            values[k - 1] = values[k]
        n -= 1
    keys[n] = key
    actions[n] = action
    values[n] = 1.0
    length[0] = n + 1


@njit(cache=True, inline="always")
def mark_trace(traces: Traces, row: int, code: int, action: int, accumulating: bool,
               grlpr: bool) -> None:
    """Mark the features of (o, a): its row, and for GRLPR also its psi_r tile."""
    _mark(traces.row, traces.action, traces.value, traces.length, row, action, accumulating)
    if grlpr:
        _mark(traces.coarse_code, traces.coarse_action, traces.coarse_value,
              traces.coarse_length, code, action, accumulating)


@njit(cache=True, inline="always")
def apply_td(table: QTable, traces: Traces, delta: float, lp: LearnParams) -> None:
    """Move every traced weight by alpha * delta * e (each GRLPR tiling by its share of that)."""
    step = lp.alpha * delta * lp.tiling_share
    for k in range(traces.length[0]):
        table.values[traces.row[k], traces.action[k]] += step * traces.value[k]
    if lp.grlpr:
        for k in range(traces.coarse_length[0]):
            table.coarse[traces.coarse_code[k], traces.coarse_action[k]] += (
                step * traces.coarse_value[k])


@njit(cache=True, inline="always")
def _decay(keys: np.ndarray, actions: np.ndarray, values: np.ndarray, length: np.ndarray,
           factor: float, cutoff: float) -> None:
    kept = 0
    for k in range(length[0]):
        value = values[k] * factor
        if value >= cutoff:
            keys[kept] = keys[k]
            actions[kept] = actions[k]
            values[kept] = value
            kept += 1
    length[0] = kept


@njit(cache=True, inline="always")
def decay_traces(traces: Traces, factor: float, cutoff: float) -> None:
    _decay(traces.row, traces.action, traces.value, traces.length, factor, cutoff)
    _decay(traces.coarse_code, traces.coarse_action, traces.coarse_value,
           traces.coarse_length, factor, cutoff)


@njit(cache=True, inline="always")
def clear_traces(traces: Traces) -> None:
    traces.length[0] = 0
    traces.coarse_length[0] = 0


@njit(cache=True, inline="always")
def td_error(reward: float, q_now: float, q_next: np.ndarray,
             terminal: bool, gamma: float) -> float:
    """Watkins: bootstrap from the greedy value of the next observation (0 at a terminal)."""
    if terminal:
        return reward - q_now
    return reward + gamma * q_next.max() - q_now


@njit(cache=True, inline="always")
def learn_step(table: QTable, traces: Traces, row: int, code: int, action: int,
               reward: float, q_next: np.ndarray, next_action: int, terminal: bool,
               running: bool, lp: LearnParams, q_scratch: np.ndarray) -> float:
    """One update of Watkins' Q(lambda) after taking ``action`` in (row, code); returns delta.

    ``q_next`` holds Q(o', .) (ignored at a terminal); ``next_action`` is the action chosen in
    o' (only when the episode goes on: ``running``). Traces decay after a greedy next action
    and are cut after an exploratory one.
    """
    q_values(table, row, code, lp.grlpr, q_scratch)
    delta = td_error(reward, q_scratch[action], q_next, terminal, lp.gamma)
    mark_trace(traces, row, code, action, lp.accumulating, lp.grlpr)
    apply_td(table, traces, delta, lp)
    if running:
        if is_greedy(q_next, next_action):
            decay_traces(traces, lp.gamma * lp.lam, lp.trace_cutoff)
        else:
            clear_traces(traces)  # Watkins: cut the traces after an exploratory action
    return delta
