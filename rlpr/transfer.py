"""Strategy transfer to psi_r alone: Eq. (2), Eq. (5), conf (Eq. 3), Conf (Eq. 4) (Section 5.2).

A learned policy is a table over the visited observations o = (c, o'): ``c`` the landmark
vector, ``o'`` the psi_r code. Transfer drops ``c``: for every RLPR code o' it averages what the
observations with that o' say about each action, giving Q'(o', a) over all ``num_codes = 2**bits``
codes. The functions here are pure and vectorised (``np.bincount`` over the slot ``o' * A + a``);
``docs/transfer.md`` states the equations as implemented and which readings of the paper are ours.
Saving and loading a transferred policy (the "rlpr-only" file) is :mod:`rlpr.policy`'s.

Convention throughout [paper]: ``Q = 0`` means "no information" (the table is zero-initialised),
so zero entries are never counted as data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class TransferredPolicy:
    """A policy pi' over the RLPR observation space O' = {psi_r(s)}.

    Attributes:
        q: ``(num_codes, A) float64``, Q'(o', a); 0 where no observation gave data.
        support: ``(num_codes,) int64``, how many observations (c, o') contributed to o'
            (those with at least one non-zero Q value).
        has_data: ``(num_codes, A) bool``, some contributing (c, o') had Q((c, o'), a) != 0,
            i.e. the denominator of Eq. (2) / Eq. (5) is positive. Q' may still be 0 where
            ``has_data`` is True (votes or signed values that cancel).
    """

    q: FloatArray
    support: IntArray
    has_data: BoolArray

    @property
    def num_codes(self) -> int:
        return int(self.q.shape[0])

    @property
    def num_actions(self) -> int:
        return int(self.q.shape[1])


# --- inputs -----------------------------------------------------------------------------------


def _as_codes(obs_rlpr: ArrayLike, num_codes: int, name: str = "obs_rlpr") -> IntArray:
    codes = np.asarray(obs_rlpr)
    if codes.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array of psi_r codes, got shape {codes.shape}")
    if codes.size and not np.issubdtype(codes.dtype, np.integer):
        raise ValueError(f"{name}: expected integer psi_r codes, got dtype {codes.dtype}")
    codes = codes.astype(np.int64, copy=False)
    if codes.size and (codes.min() < 0 or codes.max() >= num_codes):
        raise ValueError(
            f"{name}: expected codes in [0, {num_codes}), "
            f"got values in [{codes.min()}, {codes.max()}]"
        )
    return codes


def _as_q(q: ArrayLike, name: str = "q") -> FloatArray:
    values = np.asarray(q, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] == 0:
        raise ValueError(
            f"{name}: expected a 2-D array (n, A) with A >= 1, got shape {values.shape}"
        )
    if not np.isfinite(values).all():
        raise ValueError(f"{name}: expected finite Q-values, found NaN or infinity")
    return values


def _check_inputs(obs_rlpr: ArrayLike, q: ArrayLike, num_codes: int) -> tuple[IntArray, FloatArray]:
    if int(num_codes) != num_codes or num_codes < 1:
        raise ValueError(f"num_codes: expected a positive integer, got {num_codes!r}")
    values = _as_q(q)
    codes = _as_codes(obs_rlpr, int(num_codes))
    if codes.shape[0] != values.shape[0]:
        raise ValueError(
            f"obs_rlpr and q: expected one code per Q row, got {codes.shape[0]} codes "
            f"and {values.shape[0]} rows"
        )
    return codes, values


def effective_q(q: ArrayLike, obs_rlpr: ArrayLike, coarse: ArrayLike) -> FloatArray:
    """The value of each visited observation of a GRLPR policy: ``q_fine + coarse[o']``.

    ``q`` is the fine tiling ``(n, A)``, ``coarse`` the psi_r tile ``(2**bits, A)``. Pass the
    result to :func:`weighted_transfer` / :func:`vote_transfer` as ``q``. Only visited
    observations are in the table, so a coarse tile alone never creates a row.
    """
    fine = _as_q(q)
    tiles = _as_q(coarse, name="coarse")
    if tiles.shape[1] != fine.shape[1]:
        raise ValueError(
            f"coarse: expected {fine.shape[1]} actions like q, got shape {tiles.shape}"
        )
    codes = _as_codes(obs_rlpr, tiles.shape[0])
    if codes.shape[0] != fine.shape[0]:
        raise ValueError(
            f"obs_rlpr and q: expected one code per Q row, got {codes.shape[0]} codes "
            f"and {fine.shape[0]} rows"
        )
    return fine + tiles[codes]


# --- Eq. (2) and Eq. (5) ----------------------------------------------------------------------


def _average_per_code(
    codes: IntArray, contribution: FloatArray, counted: BoolArray, num_codes: int
) -> TransferredPolicy:
    """Sum ``contribution`` and count ``counted`` per (o', a); divide where the count is > 0."""
    num_actions = contribution.shape[1]
    slots = (codes[:, None] * num_actions + np.arange(num_actions)).ravel()
    size = num_codes * num_actions
    total = np.bincount(slots, weights=contribution.ravel(), minlength=size)
    count = np.bincount(slots, weights=counted.ravel(), minlength=size)
    total = total.reshape(num_codes, num_actions)
    count = count.reshape(num_codes, num_actions)
    has_data = count > 0
    q_prime = np.zeros((num_codes, num_actions), dtype=np.float64)
    np.divide(total, count, out=q_prime, where=has_data)
    visited = counted.any(axis=1)
    support = np.bincount(codes[visited], minlength=num_codes).astype(np.int64)
    return TransferredPolicy(q=q_prime, support=support, has_data=has_data)


def weighted_transfer(obs_rlpr: ArrayLike, q: ArrayLike, num_codes: int) -> TransferredPolicy:
    """Eq. (2): the weighted average of Q((c, o'), a) over the landmark vectors c.

    Q'(o', a) = sum_c (max_b |Q((c, o'), b)|)^-1 Q((c, o'), a) / #{((c, o'), a) | Q != 0}

    Our reading of the denominator: per (o', a), the number of landmark vectors c with
    Q((c, o'), a) != 0, so Q'(o', a) is the mean of the scaled non-zero values and lies in
    [-1, 1]. A row whose max |Q| is 0 (all zero, no data) contributes nothing to the sum, the
    count or ``support``. Where the count is 0, Q'(o', a) = 0 and ``has_data`` is False.

    Args:
        obs_rlpr: ``(n,)`` psi_r code o' of each visited observation (c, o'); one row per
            distinct observation.
        q: ``(n, A)`` Q((c, o'), a); for GRLPR the :func:`effective_q`.
        num_codes: size of O', ``2**bits``.
    """
    codes, values = _check_inputs(obs_rlpr, q, num_codes)
    max_abs = np.abs(values).max(axis=1, keepdims=True)
    scaled = np.divide(values, max_abs, out=np.zeros_like(values), where=max_abs > 0)
    return _average_per_code(codes, scaled, values != 0, int(num_codes))


def votes(q: ArrayLike) -> FloatArray:
    """phi of Eq. (5) per row: +1 for the greedy action(s), -1 for the worst, 0 otherwise.

    Max and min are over all actions of the row, as written. Our readings:
    - several actions share the maximum (minimum): each gets +1 (-1);
    - all actions equal and non-zero (max == min): the first case of the definition applies,
      so every action gets +1;
    - an entry with Q = 0 is an action without data and gets 0 (it is not counted in the
      denominator either, so a -1 vote there would have nothing to divide by). It still takes
      part in the max and min: in (-0.8, 0, 0) the visited action is the minimum and gets -1.
    """
    values = _as_q(q)
    is_max = values == values.max(axis=1, keepdims=True)
    is_min = values == values.min(axis=1, keepdims=True)
    phi = np.where(is_max, 1.0, np.where(is_min, -1.0, 0.0))
    phi[values == 0] = 0.0
    return phi


def vote_transfer(obs_rlpr: ArrayLike, q: ArrayLike, num_codes: int) -> TransferredPolicy:
    """Eq. (5): the average over the landmark vectors c of the votes phi((c, o'), a).

    Q'(o', a) = sum_c phi((c, o'), a) / #{Q((c, o'), a) != 0}, with phi as in :func:`votes`
    and the denominator read per (o', a) as in :func:`weighted_transfer`. All-zero rows
    (unvisited) are skipped. Q' lies in [-1, 1].
    """
    codes, values = _check_inputs(obs_rlpr, q, num_codes)
    return _average_per_code(codes, votes(values), values != 0, int(num_codes))


# --- Eq. (3) and Eq. (4) ----------------------------------------------------------------------


def observation_confidence(q_prime: ArrayLike, has_data: ArrayLike | None = None) -> FloatArray:
    """Eq. (3): conf(o') = (1/#A) sum_a (max_b Q'(o', b) - Q'(o', a)) if Q'(o', a) != 0 for all a.

    Else 0. By default the condition is the paper's literal ``Q'(o', a) != 0``; pass
    ``has_data`` (from :class:`TransferredPolicy`) to test "every action has data" instead,
    which differs only where votes or signed values cancel to exactly 0.
    """
    values = _as_q(q_prime, name="q_prime")
    if has_data is None:
        complete = (values != 0).all(axis=1)
    else:
        data = np.asarray(has_data, dtype=bool)
        if data.shape != values.shape:
            raise ValueError(f"has_data: expected shape {values.shape}, got {data.shape}")
        complete = data.all(axis=1)
    gap = (values.max(axis=1, keepdims=True) - values).mean(axis=1)
    return np.where(complete, gap, 0.0)


def policy_confidence(q_prime: ArrayLike, has_data: ArrayLike | None = None) -> float:
    """Eq. (4): Conf(pi') = sum_o' conf(o') / #{o' | conf(o') != 0}; 0.0 when no conf is != 0."""
    conf = observation_confidence(q_prime, has_data)
    nonzero = int(np.count_nonzero(conf))
    return float(conf.sum() / nonzero) if nonzero else 0.0


# --- transfer-initialised learning ------------------------------------------------------------


def initial_q_from_transfer(obs_rlpr_new: ArrayLike, q_prime: ArrayLike) -> FloatArray:
    """Initial Q((c, o'), a) = Q'(o', a) for unvisited observations (end of Section 5.2).

    ``obs_rlpr_new`` ``(n,)`` are the psi_r codes of observations seen for the first time;
    returns a new ``(n, A) float64`` array the learner writes into its table.
    :func:`rlpr.training.initialise_from_transfer` starts a training run with these values.
    """
    values = _as_q(q_prime, name="q_prime")
    codes = _as_codes(obs_rlpr_new, values.shape[0], name="obs_rlpr_new")
    return values[codes]
