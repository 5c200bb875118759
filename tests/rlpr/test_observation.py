"""psi = (c1..c7, psi_r): encoding, decoding and the readable form."""

from __future__ import annotations

import doctest
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rlpr.observation
from rlpr.observation import Observation, decode, describe, describe_bits, encode
from rlpr.regions import VARIANTS, Variant, bit_labels, num_bits


@st.composite
def observations(draw: st.DrawFn) -> tuple[Observation, int]:
    variant: Variant = draw(st.sampled_from(VARIANTS))
    num_landmarks = draw(st.integers(0, 60))
    num_rays = draw(st.integers(1, 9))
    landmarks = tuple(draw(st.lists(st.integers(-1, num_landmarks - 1), min_size=num_rays,
                                    max_size=num_rays)))  # fmt: skip
    rlpr = draw(st.integers(0, (1 << num_bits(variant)) - 1))
    return Observation(landmarks, rlpr, variant), num_landmarks


@settings(max_examples=500, derandomize=True)
@given(case=observations())
def test_encode_decode_round_trip(case: tuple[Observation, int]) -> None:
    obs, num_landmarks = case
    code = encode(obs.landmarks, obs.rlpr, variant=obs.variant, num_landmarks=num_landmarks)
    assert code >= 0
    assert code & ((1 << num_bits(obs.variant)) - 1) == obs.rlpr  # psi_r in the low bits
    back = decode(code, num_rays=len(obs.landmarks), variant=obs.variant,
                  num_landmarks=num_landmarks)  # fmt: skip
    assert back == obs


def test_codes_are_distinct_and_dense() -> None:
    # 2 rays, 2 landmarks: base 3, 11 bits -> the codes fill [0, 9 * 2**11) exactly once.
    codes = {
        encode((a, b), rlpr, variant="eq1", num_landmarks=2)
        for a in (-1, 0, 1)
        for b in (-1, 0, 1)
        for rlpr in range(1 << 11)
    }
    assert codes == set(range(9 << 11))


def test_mixed_radix_layout() -> None:
    # c1 is the least significant digit, ids are shifted by one ("-" = 0).
    assert encode((-1, -1), 5, variant="eq1", num_landmarks=4) == 5
    assert encode((0, -1), 0, variant="eq1", num_landmarks=4) == 1 << 11
    assert encode((-1, 0), 0, variant="eq1", num_landmarks=4) == 5 << 11
    assert encode((3, 2), 1, variant="split", num_landmarks=4) == ((4 + 3 * 5) << 13) | 1


def test_no_landmark_information_gives_psi_r_itself() -> None:
    code = encode((-1,) * 7, 0b101, variant="eq1", num_landmarks=0)
    assert code == 0b101
    assert decode(code, num_rays=7, variant="eq1", num_landmarks=0).landmarks == (-1,) * 7


def test_bad_input_is_rejected_with_what_was_expected() -> None:
    with pytest.raises(ValueError, match="expected -1"):
        encode((0, 4), 0, variant="eq1", num_landmarks=4)
    with pytest.raises(ValueError, match=r"2\*\*11"):
        encode((0, 1), 1 << 11, variant="eq1", num_landmarks=4)
    with pytest.raises(ValueError, match="more"):
        decode(encode((1, 1, 1), 0, num_landmarks=4), num_rays=2, num_landmarks=4)
    with pytest.raises(ValueError, match="non-negative"):
        decode(-1, num_rays=2, num_landmarks=4)


def test_describe() -> None:
    rlpr = (1 << 1) | (1 << 2) | (1 << 8)
    obs = Observation((3, 3, -1, 7, 7, -1, -1), rlpr, "eq1")
    assert describe(obs) == "c = (3, 3, -, 7, 7, -, -); tau'(R2) tau'(R3) tau(R11)"
    assert describe(Observation((-1, 0), 0, "split")) == "c = (-, 0); no RLPR bits set"
    split = describe(Observation((1,), (1 << 2) | (1 << 12), "split"))
    assert split == "c = (1); tau'(R3a) tau(R13)"


@pytest.mark.parametrize("variant", VARIANTS)
def test_describe_bits(variant: Variant) -> None:
    code = 0b1001
    bits = describe_bits(variant, code)
    assert [label for label, _ in bits] == bit_labels(variant)
    assert [on for _, on in bits] == [k in (0, 3) for k in range(num_bits(variant))]


def test_module_doctest() -> None:
    result = doctest.testmod(rlpr.observation)
    assert result.attempted > 0 and result.failed == 0


def test_docs_rlpr_md_examples_run() -> None:
    path = Path(__file__).resolve().parents[2] / "docs" / "rlpr.md"
    result = doctest.testfile(str(path), module_relative=False)
    assert result.attempted >= 6 and result.failed == 0
