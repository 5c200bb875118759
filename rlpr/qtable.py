"""A sparse Q table keyed by the observation psi = (c1..c7, psi_r), for numba.

Open addressing with linear probing over a power-of-two slot array; rows are dense and
numbered in the order observations were first seen, so a row index is a compact id of a
visited observation. The table grows between compiled calls (:func:`ensure_room`), never
inside one.

For GRLPR the rows hold the fine tiling over (c, psi_r) and ``coarse`` the tiling over psi_r
alone: Q(o, a) = values[row(o), a] + coarse[psi_r(o), a]. ``init`` is the value a new row
starts with (zero, or a transferred Q'(o', a) for transfer-initialised learning).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, uint64

EMPTY = -1
_FNV_OFFSET = np.uint64(1469598103934665603)
_FNV_PRIME = np.uint64(1099511628211)


class QTable(NamedTuple):
    slots: np.ndarray  # (capacity,) int64: row index or EMPTY; capacity a power of two
    keys: np.ndarray  # (max_rows, key_length) int32: landmark ids then the psi_r code
    values: np.ndarray  # (max_rows, num_actions) float64
    coarse: np.ndarray  # (num_codes, num_actions) float64 (GRLPR's coarse tiling)
    init: np.ndarray  # (num_codes, num_actions) float64: value of a new row, by psi_r
    filled: np.ndarray  # (1,) int64 rows in use

    @property
    def num_rows(self) -> int:
        return int(self.filled[0])


def new_table(key_length: int, num_actions: int, num_codes: int, rows: int = 4096) -> QTable:
    capacity = 1 << max(4, int(np.ceil(np.log2(rows * 2))))
    return QTable(
        slots=np.full(capacity, EMPTY, np.int64),
        keys=np.zeros((rows, key_length), np.int32),
        values=np.zeros((rows, num_actions), np.float64),
        coarse=np.zeros((num_codes, num_actions), np.float64),
        init=np.zeros((num_codes, num_actions), np.float64),
        filled=np.zeros(1, np.int64),
    )


@njit(cache=True)
def _hash(key: np.ndarray) -> np.uint64:
    h = _FNV_OFFSET
    for v in key:
        h ^= uint64(v & 0xFFFFFFFF)
        h *= _FNV_PRIME
    h ^= h >> uint64(29)
    return h


@njit(cache=True, inline="always")
def _slot_of(slots: np.ndarray, keys: np.ndarray, key: np.ndarray) -> int:
    """Index of the slot holding ``key``, or of the empty slot where it would go."""
    mask = uint64(slots.shape[0] - 1)
    s = int(_hash(key) & mask)
    while True:
        row = slots[s]
        if row == EMPTY:
            return s
        same = True
        for j in range(key.shape[0]):
            if keys[row, j] != key[j]:
                same = False
                break
        if same:
            return s
        s = int((uint64(s) + uint64(1)) & mask)


@njit(cache=True, inline="always")
def find(table: QTable, key: np.ndarray) -> int:
    """Row of ``key``, or EMPTY when the observation was never seen."""
    return table.slots[_slot_of(table.slots, table.keys, key)]


@njit(cache=True, inline="always")
def find_or_insert(table: QTable, key: np.ndarray) -> int:
    """Row of ``key``, inserting it (with ``init`` values) if new; EMPTY if the table is full."""
    s = _slot_of(table.slots, table.keys, key)
    row = table.slots[s]
    if row != EMPTY:
        return row
    row = table.filled[0]
    if row >= table.keys.shape[0] or 2 * (row + 1) > table.slots.shape[0]:
        return EMPTY
    table.slots[s] = row
    table.keys[row, :] = key
    code = key[key.shape[0] - 1]
    table.values[row, :] = table.init[code, :]
    table.filled[0] = row + 1
    return row


@njit(cache=True)
def _rehash(slots: np.ndarray, keys: np.ndarray, count: int) -> None:
    for row in range(count):
        s = _slot_of(slots, keys, keys[row])
        slots[s] = row


def ensure_room(table: QTable, extra_rows: int) -> QTable:
    """The same table, or a larger copy with room for ``extra_rows`` more rows."""
    need = table.num_rows + extra_rows
    if need <= table.keys.shape[0] and 2 * need <= table.slots.shape[0]:
        return table
    rows = max(need, 2 * table.keys.shape[0])
    grown = new_table(table.keys.shape[1], table.values.shape[1], table.coarse.shape[0], rows)
    n = table.num_rows
    grown.keys[:n] = table.keys[:n]
    grown.values[:n] = table.values[:n]
    grown.coarse[:] = table.coarse
    grown.init[:] = table.init
    grown.filled[0] = n
    _rehash(grown.slots, grown.keys, n)
    return grown


def table_from_rows(keys: np.ndarray, values: np.ndarray, coarse: np.ndarray,
                    init: np.ndarray | None = None) -> QTable:
    """Rebuild a table from saved rows (see :mod:`rlpr.policy`)."""
    n = keys.shape[0]
    table = new_table(keys.shape[1], values.shape[1], coarse.shape[0], max(n, 16) * 2)
    table.keys[:n] = keys
    table.values[:n] = values
    table.coarse[:] = coarse
    if init is not None:
        table.init[:] = init
    table.filled[0] = n
    _rehash(table.slots, table.keys, n)
    return table
