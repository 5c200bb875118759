"""Section 5.2: Eq. (2), Eq. (5), conf (Eq. 3), Conf (Eq. 4) against hand-computed tables.

Every expected value below was worked out by hand from the formula (the arithmetic is in the
comments); the randomized tests compare the vectorised code with plain loops written here.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import ArrayLike

from rlpr.policy import POLICY_FORMAT, load_transferred, save_transferred
from rlpr.transfer import (
    TransferredPolicy,
    effective_q,
    initial_q_from_transfer,
    observation_confidence,
    policy_confidence,
    vote_transfer,
    votes,
    weighted_transfer,
)

Transfer = Callable[[ArrayLike, ArrayLike, int], TransferredPolicy]

# --- Eq. (2) ----------------------------------------------------------------------------------

# rows (c, o') -> Q((c, o'), a), three actions, four codes
WEIGHTED_CODES = np.array([1, 1, 2, 3], dtype=np.int32)
WEIGHTED_Q = np.array(
    [
        [2.0, -1.0, 0.0],  # o'=1: max|Q| = 2   -> (1, -0.5, 0), a=2 has no data
        [0.5, 0.25, -0.5],  # o'=1: max|Q| = 0.5 -> (1, 0.5, -1)
        [0.0, 0.0, 0.0],  # o'=2: all zero -> contributes nothing
        [-4.0, -2.0, -1.0],  # o'=3: max|Q| = 4  -> (-1, -0.5, -0.25)
    ]
)


def test_weighted_transfer_hand_computed() -> None:
    policy = weighted_transfer(WEIGHTED_CODES, WEIGHTED_Q, num_codes=4)
    expected = np.array(
        [
            [0.0, 0.0, 0.0],  # no observation
            [(1 + 1) / 2, (-0.5 + 0.5) / 2, -1 / 1],  # a=2: only one c has Q != 0
            [0.0, 0.0, 0.0],  # only an all-zero row
            [-1.0, -0.5, -0.25],
        ]
    )
    np.testing.assert_allclose(policy.q, expected, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(policy.support, [0, 2, 0, 1])
    assert policy.support.dtype == np.int64
    np.testing.assert_array_equal(
        policy.has_data,
        [[False] * 3, [True] * 3, [False] * 3, [True] * 3],
    )


def test_weighted_denominator_is_per_action_not_per_code() -> None:
    # o'=1, a=2: one non-zero entry (-0.5 / 0.5 = -1). Counting all five non-zero entries of
    # o'=1 instead would give -1/5; our reading gives -1.
    policy = weighted_transfer(WEIGHTED_CODES, WEIGHTED_Q, num_codes=4)
    assert policy.q[1, 2] == -1.0


def test_weighted_single_observation_with_negative_values() -> None:
    policy = weighted_transfer([0], [[-3.0, 1.5, 0.0]], num_codes=2)
    np.testing.assert_array_equal(policy.q, [[-1.0, 0.5, 0.0], [0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(policy.has_data, [[True, True, False], [False] * 3])
    np.testing.assert_array_equal(policy.support, [1, 0])


def test_weighted_ignores_the_scale_of_each_row() -> None:
    # the weight 1/max|Q| makes a state far from the goal (small Q) count like a near one
    near = weighted_transfer([0, 0], [[10.0, 5.0, -10.0], [0.1, 0.05, -0.1]], num_codes=1)
    np.testing.assert_allclose(near.q, [[1.0, 0.5, -1.0]])


def test_weighted_of_empty_table() -> None:
    policy = weighted_transfer(np.zeros(0, np.int32), np.zeros((0, 3)), num_codes=4)
    np.testing.assert_array_equal(policy.q, np.zeros((4, 3)))
    np.testing.assert_array_equal(policy.support, [0, 0, 0, 0])
    assert not policy.has_data.any()


# --- Eq. (5) ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("row", "phi"),
    [
        ([0.3, 0.1, -0.2], [1, 0, -1]),
        ([-1.0, -2.0, -3.0], [1, 0, -1]),  # all negative: the least negative is greedy
        ([0.5, 0.5, 0.1], [1, 1, -1]),  # two maxima: both +1
        ([0.5, 0.1, 0.1], [1, -1, -1]),  # two minima: both -1
        ([0.4, 0.4, 0.4], [1, 1, 1]),  # all equal, non-zero: max == min, +1 wins
        ([-0.4, -0.4, -0.4], [1, 1, 1]),
        ([-0.8, 0.0, 0.0], [-1, 0, 0]),  # zeros are the max but have no data
        ([0.2, 0.0, 0.0], [1, 0, 0]),  # zeros are the min but have no data
        ([0.5, 0.0, 0.2], [1, 0, 0]),  # 0.2 is neither max nor min
        ([0.0, 0.0, 0.0], [0, 0, 0]),
    ],
)
def test_votes(row: list[float], phi: list[int]) -> None:
    np.testing.assert_array_equal(votes([row]), [phi])


VOTE_CODES = np.array([0, 0, 0, 1, 1, 1, 2, 3], dtype=np.int64)
VOTE_Q = np.array(
    [
        [0.3, 0.1, -0.2],  # o'=0 phi (1, 0, -1)
        [0.5, 0.5, 0.1],  # o'=0 phi (1, 1, -1)
        [-0.8, 0.0, 0.0],  # o'=0 phi (-1, 0, 0), counted (1, 0, 0)
        [0.4, 0.4, 0.4],  # o'=1 phi (1, 1, 1)
        [0.2, 0.0, 0.0],  # o'=1 phi (1, 0, 0), counted (1, 0, 0)
        [0.2, 0.1, 0.1],  # o'=1 phi (1, -1, -1)
        [0.0, 0.0, 0.0],  # o'=2 unvisited: skipped
        [0.5, 0.0, 0.2],  # o'=3 phi (1, 0, 0), counted (1, 0, 1)
    ]
)


def test_vote_transfer_hand_computed() -> None:
    policy = vote_transfer(VOTE_CODES, VOTE_Q, num_codes=4)
    expected = np.array(
        [
            [(1 + 1 - 1) / 3, (0 + 1) / 2, (-1 - 1) / 2],
            [(1 + 1 + 1) / 3, (1 - 1) / 2, (1 - 1) / 2],
            [0.0, 0.0, 0.0],
            [1 / 1, 0.0, 0 / 1],
        ]
    )
    np.testing.assert_allclose(policy.q, expected, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(policy.support, [3, 3, 0, 1])
    np.testing.assert_array_equal(
        policy.has_data,
        [[True] * 3, [True] * 3, [False] * 3, [True, False, True]],
    )


def test_vote_single_observation() -> None:
    policy = vote_transfer([1], [[-3.0, 1.5, 0.0]], num_codes=2)
    np.testing.assert_array_equal(policy.q, [[0.0, 0.0, 0.0], [-1.0, 1.0, 0.0]])
    np.testing.assert_array_equal(policy.support, [0, 1])
    np.testing.assert_array_equal(policy.has_data, [[False] * 3, [True, True, False]])


def test_vote_ignores_magnitudes() -> None:
    # votes depend only on the order within a row: 9.9 vs 10 counts like 0.2 vs 0.1
    rows = [[10.0, 9.9, -10.0], [0.1, 0.2, 0.0]]
    np.testing.assert_allclose(vote_transfer([0, 0], rows, 1).q, [[(1 - 0) / 2, (0 + 1) / 2, -1]])


# --- Eq. (3) and Eq. (4) ----------------------------------------------------------------------


def test_observation_confidence_hand_computed() -> None:
    q_prime = np.array(
        [
            [1.0, 0.5, -1.0],  # max 1: (0 + 0.5 + 2) / 3 = 5/6
            [0.2, 0.2, 0.2],  # all equal: 0
            [0.5, 0.0, 0.1],  # an action with Q' = 0: 0
            [0.0, 0.0, 0.0],  # no data: 0
            [-0.5, -1.0, -0.5],  # max -0.5: (0 + 0.5 + 0) / 3 = 1/6
        ]
    )
    conf = observation_confidence(q_prime)
    np.testing.assert_allclose(conf, [5 / 6, 0.0, 0.0, 0.0, 1 / 6], rtol=1e-15)
    # Eq. (4): the all-equal row has conf 0 and is not counted
    assert policy_confidence(q_prime) == pytest.approx((5 / 6 + 1 / 6) / 2, rel=1e-15)


def test_confidence_of_the_vote_example() -> None:
    policy = vote_transfer(VOTE_CODES, VOTE_Q, num_codes=4)
    # o'=0: Q' = (1/3, 1/2, -1), max 1/2: (1/6 + 0 + 3/2) / 3 = 5/9
    # o'=1: Q' = (1, 0, 0): literally 0 (an action has Q' = 0)
    # o'=3: Q' = (1, 0, 0), a=1 has no data: 0
    np.testing.assert_allclose(observation_confidence(policy.q), [5 / 9, 0, 0, 0], atol=1e-15)
    assert policy_confidence(policy.q) == pytest.approx(5 / 9, rel=1e-15)
    # with has_data, o'=1 counts (its zeros are cancelled votes): (0 + 1 + 1) / 3 = 2/3
    np.testing.assert_allclose(
        observation_confidence(policy.q, policy.has_data), [5 / 9, 2 / 3, 0, 0], atol=1e-15
    )
    assert policy_confidence(policy.q, policy.has_data) == pytest.approx((5 / 9 + 2 / 3) / 2)


def test_confidence_of_the_weighted_example() -> None:
    policy = weighted_transfer(WEIGHTED_CODES, WEIGHTED_Q, num_codes=4)
    # o'=1: Q' = (1, 0, -1) -> literally 0; with has_data (0 + 1 + 2) / 3 = 1
    # o'=3: Q' = (-1, -0.5, -0.25), max -0.25: (0.75 + 0.25 + 0) / 3 = 1/3
    assert policy_confidence(policy.q) == pytest.approx(1 / 3, rel=1e-15)
    assert policy_confidence(policy.q, policy.has_data) == pytest.approx((1 + 1 / 3) / 2)


def test_policy_confidence_is_zero_without_confident_observations() -> None:
    assert policy_confidence(np.zeros((4, 3))) == 0.0
    assert policy_confidence([[0.3, 0.3, 0.3], [0.1, 0.0, 0.2]]) == 0.0


# --- GRLPR and initialisation -----------------------------------------------------------------


def test_effective_q_adds_the_coarse_tile() -> None:
    fine = np.array([[1.0, 0.0], [0.0, -1.0], [0.5, 0.5]])
    coarse = np.array([[0.0, 0.0], [10.0, 20.0], [-1.0, 1.0], [0.0, 0.0]])
    got = effective_q(fine, [1, 2, 1], coarse)
    np.testing.assert_array_equal(got, [[11.0, 20.0], [-1.0, 0.0], [10.5, 20.5]])


def test_effective_q_rejects_mismatched_actions() -> None:
    with pytest.raises(ValueError, match="coarse"):
        effective_q(np.zeros((2, 3)), [0, 1], np.zeros((4, 2)))


def test_initial_q_from_transfer() -> None:
    q_prime = np.array([[0.1, 0.2], [0.3, 0.4], [0.5, 0.6], [0.7, 0.8]])
    initial = initial_q_from_transfer(np.array([3, 0, 3], dtype=np.int32), q_prime)
    np.testing.assert_array_equal(initial, [[0.7, 0.8], [0.1, 0.2], [0.7, 0.8]])
    initial[0, 0] = 99.0  # the learner owns the result; Q' must stay as it was
    assert q_prime[3, 0] == 0.7
    with pytest.raises(ValueError, match=r"obs_rlpr_new: expected codes in \[0, 4\)"):
        initial_q_from_transfer([4], q_prime)


# --- input checks -----------------------------------------------------------------------------


@pytest.mark.parametrize("transfer", [weighted_transfer, vote_transfer])
@pytest.mark.parametrize(
    ("codes", "q", "message"),
    [
        ([0, 4], np.ones((2, 3)), r"expected codes in \[0, 4\), got values in \[0, 4\]"),
        ([0, -1], np.ones((2, 3)), r"expected codes in \[0, 4\)"),
        ([0], np.ones((2, 3)), "got 1 codes and 2 rows"),
        ([0.0, 1.0], np.ones((2, 3)), "expected integer psi_r codes"),
        ([0, 1], [[1.0, np.nan, 0.0], [0.0, 0.0, 0.0]], "NaN or infinity"),
        ([0, 1], np.ones(2), r"expected a 2-D array \(n, A\)"),
    ],
)
def test_transfer_rejects_bad_input(
    transfer: Transfer, codes: list[float], q: ArrayLike, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        transfer(codes, q, 4)


# --- randomized: vectorised == plain loops from the formulas ----------------------------------


def loop_weighted(
    codes: list[int], q: list[list[float]], num_codes: int, num_actions: int
) -> list[list[float]]:
    """Eq. (2) read literally, one (o', a) at a time."""
    result = [[0.0] * num_actions for _ in range(num_codes)]
    for o in range(num_codes):
        for a in range(num_actions):
            total, count = 0.0, 0
            for code, row in zip(codes, q, strict=True):
                if code != o:
                    continue
                weight = max(abs(v) for v in row)
                if weight == 0:
                    continue
                total += row[a] / weight
                if row[a] != 0:
                    count += 1
            result[o][a] = total / count if count else 0.0
    return result


def loop_phi(row: list[float], a: int) -> int:
    if row[a] == 0:
        return 0
    if row[a] == max(row):
        return 1
    if row[a] == min(row):
        return -1
    return 0


def loop_vote(
    codes: list[int], q: list[list[float]], num_codes: int, num_actions: int
) -> list[list[float]]:
    """Eq. (5) read literally, one (o', a) at a time."""
    result = [[0.0] * num_actions for _ in range(num_codes)]
    for o in range(num_codes):
        for a in range(num_actions):
            total, count = 0, 0
            for code, row in zip(codes, q, strict=True):
                if code == o and row[a] != 0:
                    total += loop_phi(row, a)
                    count += 1
            result[o][a] = total / count if count else 0.0
    return result


def loop_support(codes: list[int], q: list[list[float]], num_codes: int) -> list[int]:
    return [
        sum(1 for c, row in zip(codes, q, strict=True) if c == o and any(row))
        for o in range(num_codes)
    ]


def random_table(seed: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Small tables with many zeros, ties, repeated codes and negative values."""
    rng = np.random.default_rng(seed)
    num_codes = int(rng.integers(1, 9))
    n = int(rng.integers(0, 40))
    num_actions = int(rng.integers(1, 6))
    codes = rng.integers(0, num_codes, n)
    q = rng.integers(-2, 3, (n, num_actions)) * rng.choice([0.25, 1.0, 3.0], (n, 1))
    return codes, q.astype(np.float64), num_codes


@pytest.mark.parametrize("seed", range(40))
def test_vectorised_equals_loops(seed: int) -> None:
    codes, q, num_codes = random_table(seed)
    codes_list, q_list = codes.tolist(), q.tolist()
    for transfer, loop in ((weighted_transfer, loop_weighted), (vote_transfer, loop_vote)):
        policy = transfer(codes, q, num_codes)
        expected = np.array(loop(codes_list, q_list, num_codes, q.shape[1]))
        np.testing.assert_allclose(policy.q, expected, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(policy.support, loop_support(codes_list, q_list, num_codes))
        assert np.all(np.abs(policy.q) <= 1.0)
        assert not (policy.q[~policy.has_data]).any()


def loop_conf(q_prime: list[list[float]]) -> list[float]:
    return [
        sum(max(row) - v for v in row) / len(row) if all(v != 0 for v in row) else 0.0
        for row in q_prime
    ]


@pytest.mark.parametrize("seed", range(10))
def test_confidence_equals_loop(seed: int) -> None:
    codes, q, num_codes = random_table(seed)
    q_prime = vote_transfer(codes, q, num_codes).q
    expected = loop_conf(q_prime.tolist())
    np.testing.assert_allclose(observation_confidence(q_prime), expected, atol=1e-15)
    nonzero = [c for c in expected if c != 0]
    assert policy_confidence(q_prime) == pytest.approx(
        sum(nonzero) / len(nonzero) if nonzero else 0.0, rel=1e-12
    )


def test_transfer_of_100k_observations_is_fast() -> None:
    rng = np.random.default_rng(7)
    n, num_actions, num_codes = 100_000, 5, 2**13
    codes = rng.integers(0, num_codes, n).astype(np.int32)
    q = rng.normal(size=(n, num_actions))
    q[rng.random((n, num_actions)) < 0.3] = 0.0
    for transfer in (weighted_transfer, vote_transfer):
        best = min(_seconds(transfer, codes, q, num_codes) for _ in range(3))
        assert best < 1.0, f"{transfer.__name__}: {best:.3f} s for {n} observations"


def _seconds(transfer: Transfer, codes: np.ndarray, q: np.ndarray, num_codes: int) -> float:
    start = time.perf_counter()
    transfer(codes, q, num_codes)
    return time.perf_counter() - start


# --- the rlpr-only policy file ----------------------------------------------------------------


def example_policy() -> TransferredPolicy:
    return vote_transfer(VOTE_CODES, VOTE_Q, num_codes=4)


def test_save_and_load_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "policy.npz"
    policy = example_policy()
    save_transferred(path, policy, {"method": "vote", "num_actions": 3})
    loaded, meta = load_transferred(path)
    np.testing.assert_array_equal(loaded.q, policy.q)
    np.testing.assert_array_equal(loaded.support, policy.support)
    np.testing.assert_array_equal(loaded.has_data, policy.has_data)
    assert meta == {"kind": "rlpr-only", "method": "vote", "num_actions": 3}
    with np.load(path, allow_pickle=False) as data:
        assert str(data["format"]) == POLICY_FORMAT
        assert data["q_rlpr"].dtype == np.float64
        assert data["support"].dtype == np.int64
        assert json.loads(str(data["meta"]))["kind"] == "rlpr-only"
    assert sorted(os.listdir(tmp_path)) == ["policy.npz"]  # no temporary file left behind


def test_save_replaces_atomically_and_cleans_up_on_failure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "policy.npz"
    save_transferred(path, example_policy(), {"method": "vote"})
    before = path.read_bytes()

    def broken_replace(src: str, dst: str) -> None:
        raise OSError("disk gone")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk gone"):
        save_transferred(path, weighted_transfer(WEIGHTED_CODES, WEIGHTED_Q, 4), {})
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["policy.npz"]


def test_save_refuses_another_kind(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="meta\\['kind'\\]: expected 'rlpr-only'"):
        save_transferred(tmp_path / "p.npz", example_policy(), {"kind": "tabular"})


def test_load_file_without_has_data(tmp_path: Path) -> None:
    # the contract of docs/architecture.md names only format, meta, q_rlpr, support
    path = tmp_path / "p.npz"
    q_rlpr = np.array([[0.5, 0.0], [0.0, 0.0]])
    meta = json.dumps({"kind": "rlpr-only"})
    np.savez(path, format=POLICY_FORMAT, meta=meta, q_rlpr=q_rlpr, support=np.array([2, 0]))
    loaded, _ = load_transferred(path)
    np.testing.assert_array_equal(loaded.has_data, [[True, False], [False, False]])


def _write(path: Path, **overrides: object) -> Path:
    policy = example_policy()
    arrays: dict[str, object] = {
        "format": np.array(POLICY_FORMAT),
        "meta": np.array(json.dumps({"kind": "rlpr-only", "num_actions": 3})),
        "q_rlpr": policy.q,
        "support": policy.support,
        "has_data": policy.has_data,
    }
    arrays.update(overrides)
    np.savez(path, **{k: v for k, v in arrays.items() if v is not None})  # type: ignore[arg-type]
    return path


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"q_rlpr": None}, "missing key 'q_rlpr'"),
        ({"format": np.array("rlpr-lab-policy/0")}, "key 'format': expected 'rlpr-lab-policy/1'"),
        ({"format": np.array([1, 2])}, "key 'format': expected a string, got dtype int64"),
        ({"meta": np.array("{not json")}, "meta: expected a JSON object, found text that is not"),
        ({"meta": np.array("[1, 2]")}, "key 'meta': expected a JSON object, got list"),
        ({"meta": np.array('{"kind": "tabular"}')}, "expected kind 'rlpr-only', got 'tabular'"),
        ({"meta": np.array('{"kind": "rlpr-only", "num_actions": 5}')}, "'num_actions' is 5"),
        ({"q_rlpr": np.zeros((4, 3), np.int64)}, "key 'q_rlpr': expected float64"),
        ({"q_rlpr": np.zeros((3, 3)), "has_data": np.zeros((3, 3), bool)}, "expected 2\\*\\*bits"),
        ({"q_rlpr": np.full((4, 3), np.inf)}, "key 'q_rlpr': expected finite values"),
        ({"support": np.zeros(3, np.int64)}, r"key 'support': expected int64 \(4,\)"),
        ({"support": np.full(4, -1, np.int64)}, "key 'support': expected counts >= 0"),
        ({"support": np.zeros(4, np.int64)}, "key 'support': expected > 0 exactly"),
        ({"has_data": np.zeros((4, 3), bool)}, "non-zero values where 'has_data' is False"),
        ({"has_data": np.ones((4, 2), bool)}, r"key 'has_data': expected bool \(4, 3\)"),
        ({"meta": np.array([{"kind": "rlpr-only"}], dtype=object)}, "holds Python objects"),
    ],
)
def test_load_rejects_malformed_files(
    tmp_path: Path, overrides: dict[str, object], message: str
) -> None:
    path = _write(tmp_path / "bad.npz", **overrides)
    with pytest.raises(ValueError, match=message) as error:
        load_transferred(path)
    assert str(path) in str(error.value)


def test_load_rejects_files_that_are_not_npz(tmp_path: Path) -> None:
    text = tmp_path / "notes.npz"
    text.write_text("hello")
    with pytest.raises(ValueError, match="expected an npz policy file"):
        load_transferred(text)
    single = tmp_path / "array.npy"
    np.save(single, np.zeros(3))
    with pytest.raises(ValueError, match=r"got a single \.npy array"):
        load_transferred(single)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(_write(tmp_path / "ok.npz").read_bytes()[:200])
    with pytest.raises(ValueError, match="expected an npz policy file"):
        load_transferred(truncated)
    with pytest.raises(FileNotFoundError):
        load_transferred(tmp_path / "missing.npz")
