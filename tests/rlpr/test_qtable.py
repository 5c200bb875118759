"""The sparse Q table: insert and find, growth, collisions, negative ids, rebuilding from rows."""

from __future__ import annotations

import numpy as np
import pytest

from rlpr.qtable import (
    EMPTY,
    QTable,
    _hash,
    ensure_room,
    find,
    find_or_insert,
    new_table,
    table_from_rows,
)

KEY_LENGTH, NUM_ACTIONS, NUM_CODES = 8, 3, 64


def _keys(n: int, seed: int = 0) -> np.ndarray:
    """``n`` distinct keys: 7 landmark ids in -1..30 and a psi_r code < NUM_CODES."""
    rng = np.random.default_rng(seed)
    keys = np.concatenate([rng.integers(-1, 31, (3 * n, KEY_LENGTH - 1)),
                           rng.integers(0, NUM_CODES, (3 * n, 1))], axis=1).astype(np.int32)
    keys = np.unique(keys, axis=0)[:n]
    assert keys.shape[0] == n
    return keys[rng.permutation(n)]


def _insert_all(table: QTable, keys: np.ndarray) -> np.ndarray:
    return np.array([find_or_insert(table, k) for k in keys])


def _assert_holds(table: QTable, keys: np.ndarray) -> None:
    """Row i of ``table`` is keys[i], and find gives it back."""
    assert table.num_rows == keys.shape[0]
    np.testing.assert_array_equal(table.keys[: keys.shape[0]], keys)
    assert [find(table, k) for k in keys] == list(range(keys.shape[0]))


def test_insert_then_find() -> None:
    table = new_table(KEY_LENGTH, NUM_ACTIONS, NUM_CODES, rows=64)
    keys = _keys(40)
    assert find(table, keys[0]) == EMPTY
    rows = _insert_all(table, keys)
    assert rows.tolist() == list(range(40))  # rows numbered in the order first seen
    _assert_holds(table, keys)
    assert _insert_all(table, keys).tolist() == rows.tolist()  # again: found, not added
    assert table.num_rows == 40
    unseen = keys[0].copy()
    unseen[3] = 99
    assert find(table, unseen) == EMPTY


def test_full_table_refuses_and_ensure_room_grows_keeping_every_row() -> None:
    table = new_table(KEY_LENGTH, NUM_ACTIONS, NUM_CODES, rows=16)
    keys = _keys(3000, seed=1)
    pattern = np.arange(keys.shape[0] * NUM_ACTIONS, dtype=float).reshape(-1, NUM_ACTIONS)
    added, grown_at = 0, []
    while added < keys.shape[0]:
        row = find_or_insert(table, keys[added])
        if row == EMPTY:  # full: nothing was written
            assert table.num_rows == added
            table.values[:added] = pattern[:added]
            table.coarse[:] = 2.5
            table.init[:] = -0.5
            table = ensure_room(table, 100)
            grown_at.append(added)
            continue
        assert row == added
        added += 1
    assert len(grown_at) >= 5
    assert table.keys.shape[0] >= 3000
    assert 2 * table.num_rows <= table.slots.shape[0]  # load factor stays at most 1/2
    _assert_holds(table, keys)
    last = grown_at[-1]
    np.testing.assert_array_equal(table.values[:last], pattern[:last])  # copied rows
    assert np.all(table.values[last:added] == -0.5)  # rows added since: init, copied too
    assert np.all(table.coarse == 2.5)


def test_ensure_room_returns_the_same_table_when_it_fits() -> None:
    table = new_table(KEY_LENGTH, NUM_ACTIONS, NUM_CODES, rows=100)
    _insert_all(table, _keys(10))
    assert ensure_room(table, 50) is table
    bigger = ensure_room(table, 500)
    assert bigger is not table and bigger.keys.shape[0] >= 510
    _assert_holds(bigger, table.keys[:10])


def test_many_keys_with_colliding_home_slots_are_all_found() -> None:
    table = new_table(KEY_LENGTH, NUM_ACTIONS, NUM_CODES, rows=20_000)
    keys = _keys(20_000, seed=2)
    _insert_all(table, keys)
    mask = table.slots.shape[0] - 1
    home = np.array([int(_hash(k)) & mask for k in keys])
    assert np.unique(home).size < 0.9 * keys.shape[0]  # thousands of keys share a home slot
    _assert_holds(table, keys)


def test_keys_that_differ_only_in_sign_or_high_bits_are_distinct() -> None:
    table = new_table(KEY_LENGTH, NUM_ACTIONS, NUM_CODES, rows=64)
    base = np.zeros(KEY_LENGTH, np.int32)
    variants = []
    for value in (-1, 1, -2, 2, np.iinfo(np.int32).min, np.iinfo(np.int32).max, 1 << 16):
        for position in (0, KEY_LENGTH - 2):
            key = base.copy()
            key[position] = value
            variants.append(key)
    variants.append(np.full(KEY_LENGTH, -1, np.int32))  # nothing seen at any ray
    keys = np.stack([base, *variants])
    _insert_all(table, keys)
    _assert_holds(table, keys)


def _same_home_pairs(table: QTable, change: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """Pairs of keys that differ in one way and hash to the same home slot of ``table``."""
    mask = table.slots.shape[0] - 1
    pairs = []
    for value in range(1, 200):
        a = np.array([value % 31, value % 7, -1, 5, -1, -1, 7, value % NUM_CODES], np.int32)
        b = a.copy()
        if change == "sign":
            b[0], b[6] = -a[0], -a[6]
        elif change == "code":
            b[-1] = (a[-1] + 16 * (1 + value % 3)) % NUM_CODES
        else:  # the same low 16 bits
            b[3] = a[3] + ((1 + value % 40) << 16)
        if int(_hash(a)) & mask == int(_hash(b)) & mask:
            pairs.append((a, b))
    assert len(pairs) >= 3
    return pairs[:3]


@pytest.mark.parametrize("change", ["sign", "code", "high_bits"])
def test_keys_sharing_a_home_slot_are_told_apart(change: str) -> None:
    """Probing compares whole keys: a landmark id's sign, the psi_r code, every bit."""
    for a, b in _same_home_pairs(new_table(KEY_LENGTH, NUM_ACTIONS, NUM_CODES, rows=8), change):
        table = new_table(KEY_LENGTH, NUM_ACTIONS, NUM_CODES, rows=8)
        assert find_or_insert(table, a) == 0
        assert find(table, b) == EMPTY
        assert find_or_insert(table, b) == 1
        _assert_holds(table, np.stack([a, b]))


def test_new_rows_start_at_init_of_their_psi_r_code() -> None:
    table = new_table(KEY_LENGTH, NUM_ACTIONS, NUM_CODES, rows=64)
    table.init[:] = np.arange(NUM_CODES * NUM_ACTIONS).reshape(NUM_CODES, NUM_ACTIONS) / 7.0
    keys = _keys(30, seed=3)
    rows = _insert_all(table, keys)
    np.testing.assert_array_equal(table.values[rows], table.init[keys[:, -1]])
    table.init[:] = 0.0  # existing rows keep their values
    assert np.all(table.values[rows[keys[:, -1] > 0]] > 0)


def test_table_from_rows_round_trip() -> None:
    table = new_table(KEY_LENGTH, NUM_ACTIONS, NUM_CODES, rows=256)
    keys = _keys(200, seed=4)
    _insert_all(table, keys)
    rng = np.random.default_rng(5)
    table.values[:200] = rng.normal(size=(200, NUM_ACTIONS))
    table.coarse[:] = rng.normal(size=table.coarse.shape)
    init = rng.normal(size=table.init.shape)
    n = table.num_rows
    rebuilt = table_from_rows(table.keys[:n].copy(), table.values[:n].copy(),
                              table.coarse.copy(), init)
    _assert_holds(rebuilt, keys)
    np.testing.assert_array_equal(rebuilt.values[:n], table.values[:n])
    np.testing.assert_array_equal(rebuilt.coarse, table.coarse)
    np.testing.assert_array_equal(rebuilt.init, init)
    new_key = keys[0].copy()
    new_key[0] = 77
    row = find_or_insert(rebuilt, new_key)  # the rebuilt table has room to go on learning
    assert row == n
    np.testing.assert_array_equal(rebuilt.values[row], init[new_key[-1]])
    plain = table_from_rows(table.keys[:n], table.values[:n], table.coarse)
    assert np.all(plain.init == 0.0)


@pytest.mark.parametrize("n", [0, 1])
def test_table_from_rows_with_few_rows(n: int) -> None:
    keys = _keys(max(n, 1))[:n]
    table = table_from_rows(keys, np.ones((n, NUM_ACTIONS)), np.zeros((NUM_CODES, NUM_ACTIONS)))
    _assert_holds(table, keys)
    assert find_or_insert(table, _keys(5, seed=9)[4]) == n


def test_grlpr_coarse_tile_has_one_replacing_trace_however_many_rows_share_it() -> None:
    """Two observations with the same psi_r are traced: their shared coarse tile is one
    feature, so with replacing traces it moves by alpha/2 * delta, not twice that."""
    from rlpr.qlambda import LearnConfig, apply_td, mark_trace, new_traces

    table = new_table(key_length=8, num_actions=3, num_codes=16)
    lp = LearnConfig(grlpr=True).kernel_params()
    traces = new_traces(8)
    mark_trace(traces, 0, 5, 0, False, True)
    mark_trace(traces, 1, 5, 0, False, True)
    apply_td(table, traces, 1.0, lp)
    assert table.coarse[5, 0] == pytest.approx(0.025)
    assert table.values[0, 0] == pytest.approx(0.025)
    assert table.values[1, 0] == pytest.approx(0.025)
