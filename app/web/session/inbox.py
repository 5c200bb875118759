"""The commands a :class:`~app.web.session.session.Session` thread applies, in the order they
arrive.

Everything that changes a session goes through one of these: GUI callbacks and REST handlers
build a command and ``session.send`` it; the session thread applies it before its next step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from app.web.session.world_view import WorldView
from rlpr.qlambda import LearnConfig
from rlpr.qtable import QTable
from rlpr.regions import TauPrime, Variant
from sim.config import SimConfig


@dataclass(frozen=True)
class Play:
    """Run continuously at the session's speed."""


@dataclass(frozen=True)
class Pause:
    """Stop running; single steps still work."""


@dataclass(frozen=True)
class Step:
    """Take ``count`` steps now (a finished episode is reset first)."""

    count: int = 1


@dataclass(frozen=True)
class Reset:
    """Start a new episode, at ``pose`` (x, y, theta) or a random start."""

    pose: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class SetSpeed:
    """Steps per second while playing; None = as fast as possible."""

    steps_per_second: float | None


@dataclass(frozen=True)
class SetConfig:
    """Use a new simulator config from the next step on (rho, sigma, ...). The fields the
    session's reading sets stay the reading's (app.web.session.session_reading)."""

    config: SimConfig


@dataclass(frozen=True)
class SetLearnConfig:
    """New learning parameters (epsilon, alpha, gamma, lambda, GRLPR) from the next step on;
    GRLPR's step stays the session's reading's."""

    config: LearnConfig


@dataclass(frozen=True)
class SetReading:
    """Simulate and learn under the named reading (rlpr.readings.READINGS): a new, empty
    learner (a Q table learned under one reading's near regions and step sizes does not fit
    another's); world, noise, RLPR variant, GRLPR and learn/test mode are kept."""

    reading: str


@dataclass(frozen=True)
class SetLearning:
    """True: learn mode (epsilon-greedy, Q(lambda) updates); False: greedy test mode."""

    learning: bool


@dataclass(frozen=True)
class SetVariant:
    """Another RLPR variant: a new, empty learner."""

    variant: Variant


@dataclass(frozen=True)
class SetWorld:
    """Another world: a new simulator; the learner's table is kept (it fits any world)."""

    world: WorldView


@dataclass(frozen=True)
class AdoptPolicy:
    """Drive with ``table`` from now on (trained in the background, loaded, transferred).

    The session takes ownership: nobody else may touch ``table`` afterwards. ``learning``
    None keeps the current mode. ``reading``: the reading the table was learned under; the
    session switches to it first when it follows another one (None: the table fits the
    session's reading, or nobody knows which it was).
    """

    table: QTable
    variant: Variant
    grlpr: bool
    label: str
    learning: bool | None = None
    reading: str | None = None


@dataclass(frozen=True)
class SetView:
    """Which teaching views the frames carry (they cost time in the session thread)."""

    q_map: bool = False
    q_map_heading: float = 0.0  # rad, world frame
    traces: bool = False


@dataclass(frozen=True)
class Place:
    """Put the robot at ``pose`` (x, y, theta) by hand, in the current episode: it observes
    there, no step is taken, nothing is learned (app.web.session.exploring_agent)."""

    pose: tuple[float, float, float]


@dataclass(frozen=True)
class Turn:
    """Turn the robot on the spot by ``angle`` (rad, counter-clockwise) by hand, no step."""

    angle: float


@dataclass(frozen=True)
class Drive:
    """Take ``action`` (a person's choice, noisy as the simulator does it); ``learn``:
    Q(lambda) updates from it."""

    action: int
    learn: bool = False


@dataclass(frozen=True)
class FreezeNoise:
    """Keep the noise of the current scan while the robot is placed by hand."""

    on: bool


@dataclass(frozen=True)
class SetTauPrime:
    """How tau' is computed from now on: "piece" (the paper's Eq. (1)) or "wall" (a what-if,
    not the paper's: ``rlpr.kernels.rlpr_code_by_wall``). The session keeps it for the
    learners that follow, as it keeps the noise."""

    mode: TauPrime


@dataclass(frozen=True)
class Call:
    """Run ``fn(learner)`` in the session thread (a consistent look at the learner); the
    command's future still gets the state, ``result`` gets what ``fn`` returned."""

    fn: Callable[[Any], Any]
    result: Any  # concurrent.futures.Future


Command = (
    Play | Pause | Step | Reset | SetSpeed | SetConfig | SetLearnConfig | SetReading
    | SetLearning | SetVariant | SetWorld | AdoptPolicy | SetView | Place | Turn | Drive
    | FreezeNoise | SetTauPrime | Call
)
