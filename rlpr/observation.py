"""The observation psi(s) = (c1..c7, psi_r) of Eq. (1) and of the split variant.

``psi_l = (c1..cn)``: the landmark (wall) id seen by each of the n landmark scans, or -1 for
"-" (nothing in range, or an unreliable scan). ``psi_r``: the RLPR bits (``rlpr.regions``).

Integer encoding (mixed radix; a Python int, exact for any size)::

    code = psi_r + 2**num_bits * sum_j (c_j + 1) * base**(j - 1),   j = 1..n,
    base = num_landmarks + 1  (= max_id + 2: the ids 0..max_id and "-")

so ``code & (2**num_bits - 1)`` is psi_r (what GRLPR's coarse tiling and transfer use) and
``code >> num_bits`` is the landmark part with c1 as the least significant digit. With
``num_landmarks = 0`` (a world without landmark information) the code is psi_r itself.

>>> code = encode((3, 3, -1, 7, 7, -1, -1), 0b100000110, variant="eq1", num_landmarks=8)
>>> obs = decode(code, num_rays=7, variant="eq1", num_landmarks=8)
>>> describe(obs)
"c = (3, 3, -, 7, 7, -, -); tau'(R2) tau'(R3) tau(R11)"
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from rlpr.regions import Variant, bit_labels, num_bits

NO_LANDMARK = -1
"""The landmark id of a scan that saw nothing ("-")."""


class Observation(NamedTuple):
    """psi = (c1..cn, psi_r) in readable form."""

    landmarks: tuple[int, ...]
    """Landmark id per scan, -1 for "-"."""
    rlpr: int
    """psi_r, bit k = ``1 << k`` in the order of :func:`rlpr.regions.bit_labels`."""
    variant: Variant


def _check_num_landmarks(num_landmarks: int) -> None:
    if num_landmarks < 0:
        raise ValueError(f"num_landmarks: expected >= 0, got {num_landmarks}")


def _check_rlpr(rlpr: int, variant: Variant) -> None:
    bits = num_bits(variant)
    if not 0 <= rlpr < 1 << bits:
        raise ValueError(f"psi_r: expected an integer in [0, 2**{bits}), got {rlpr}")


def encode(
    landmarks: Sequence[int], rlpr: int, *, variant: Variant = "eq1", num_landmarks: int
) -> int:
    """The integer code of psi = (landmarks, rlpr); ids in ``[-1, num_landmarks)``."""
    rlpr = int(rlpr)
    _check_rlpr(rlpr, variant)
    _check_num_landmarks(num_landmarks)
    base = num_landmarks + 1
    digits = 0
    for c in reversed(landmarks):
        c = int(c)
        if not NO_LANDMARK <= c < num_landmarks:
            raise ValueError(f"landmark id: expected -1 ('-') or 0..{num_landmarks - 1}, got {c}")
        digits = digits * base + (c + 1)
    return (digits << num_bits(variant)) | rlpr


def decode(
    code: int, *, num_rays: int, variant: Variant = "eq1", num_landmarks: int
) -> Observation:
    """Inverse of :func:`encode`."""
    code = int(code)
    if code < 0:
        raise ValueError(f"observation code: expected a non-negative integer, got {code}")
    _check_num_landmarks(num_landmarks)
    bits = num_bits(variant)
    rlpr = code & ((1 << bits) - 1)
    digits = code >> bits
    base = num_landmarks + 1
    landmarks = []
    for _ in range(num_rays):
        digits, digit = divmod(digits, base)
        landmarks.append(digit - 1)
    if digits:
        raise ValueError(
            f"observation code {code}: expected at most {num_rays} landmark digits in base "
            f"{base}, found more"
        )
    return Observation(tuple(landmarks), rlpr, variant)


def describe_bits(variant: Variant, rlpr: int) -> list[tuple[str, bool]]:
    """Every psi_r bit of ``variant`` with its label and whether it is set in ``rlpr``."""
    _check_rlpr(int(rlpr), variant)
    return [(label, bool(int(rlpr) >> k & 1)) for k, label in enumerate(bit_labels(variant))]


def describe(obs: Observation) -> str:
    """One line, e.g. ``c = (3, 3, -, 7, 7, -, -); tau'(R2) tau'(R3) tau(R11)``."""
    scans = ", ".join("-" if c == NO_LANDMARK else str(c) for c in obs.landmarks)
    set_bits = [label for label, on in describe_bits(obs.variant, obs.rlpr) if on]
    return f"c = ({scans}); {' '.join(set_bits) if set_bits else 'no RLPR bits set'}"
