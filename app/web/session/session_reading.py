"""A session's reading (:mod:`rlpr.readings`): which simulator, near regions and learner a
named reading gives a session, and which reading a saved policy was trained under.

A session follows one reading at a time. The reading owns the fields its
:meth:`~rlpr.readings.Reading.sim` and :meth:`~rlpr.readings.Reading.learn` set (step sizes,
action noise, sensor ranges, the noise model's options, the step limit, rewards, GRLPR's
step); the session keeps the rest as the panel set them (rho, sigma, prolongation, escape
actions; epsilon, alpha, gamma, lambda, GRLPR).
"""

from __future__ import annotations

from functools import cache
from typing import Any

from pydantic import ValidationError

from rlpr.evaluation import near_depth_of
from rlpr.qlambda import LearnConfig
from rlpr.readings import READINGS, Reading, get_reading, reading_name
from sim.config import SimConfig


@cache
def _owned(reading: Reading) -> tuple[frozenset[str], frozenset[str]]:
    """The SimConfig and LearnConfig fields ``reading`` sets."""
    return frozenset(reading.sim().model_fields_set), frozenset(reading.learn().model_fields_set)


def sim_under(reading: Reading, sim: SimConfig) -> SimConfig:
    """``sim`` with the fields ``reading`` sets replaced by the reading's (noise, escape
    actions and everything else the reading leaves open kept)."""
    owned, _ = _owned(reading)
    return reading.sim(**{k: v for k, v in sim.model_dump().items() if k not in owned})


def learn_under(reading: Reading, learn: LearnConfig) -> LearnConfig:
    """``learn`` with the fields ``reading`` sets (GRLPR's step) replaced by the reading's."""
    _, owned = _owned(reading)
    return reading.learn(**{k: v for k, v in learn.model_dump().items() if k not in owned})


def check_reading(name: object) -> str:
    """``name`` if it names a reading, else ValueError naming the known ones."""
    if not isinstance(name, str):
        raise ValueError(f"expected the name of a reading (one of {', '.join(READINGS)}), "
                         f"got {name!r}")
    get_reading(name)
    return name


def policy_reading(meta: dict[str, Any]) -> str | None:
    """The named reading a policy file's ``meta`` says it was trained under: its ``reading``
    entry when that names a known reading, else the reading its training configs follow
    (``train_config``: simulator, near depth, learner); None when it says neither (a file
    from before readings, or configs of its own)."""
    named = meta.get("reading")
    if isinstance(named, str) and named in READINGS:
        return named
    train = meta.get("train_config")
    if not isinstance(train, dict) or not isinstance(train.get("sim"), dict):
        return None
    try:
        sim = SimConfig.model_validate(train["sim"])
        learn = LearnConfig.model_validate(train.get("learn") or {})
        near_depth = near_depth_of(meta)
    except (ValidationError, TypeError, ValueError):
        return None
    return reading_name(sim, near_depth, learn)
