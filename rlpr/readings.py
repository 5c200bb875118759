"""Readings: named sets of the numbers the paper leaves open.

The paper fixes the learner (epsilon, alpha, gamma, lambda), the robot's size, the seven scans,
the three actions and the noise model's 20 cm holes and mean number of pieces. It does not
give the simulator's step sizes, action noise, sensor ranges, the depth of R9..R13, how its
holes are placed, the rewards' magnitude, the step limit or how GRLPR's tilings share alpha.
A :class:`Reading` is one complete choice of all of those, each kept inside the range the
paper's words allow (the field bounds; ``docs/results/calibration/PROTOCOL.md`` gives the
reason for every range). :data:`READINGS` holds the named ones:

- ``calibrated`` (the default): the reading the calibration study chose by the rules of
  ``docs/results/calibration/PROTOCOL.md`` (``rlpr-lab reproduce calibration``);
- ``first-guess``: the values chosen once, by guess, when the simulator was first written.

The default reading is :data:`DEFAULT_READING`; its values are the defaults of
:class:`~sim.config.SimConfig`, :class:`~rlpr.training.TrainConfig` and
:class:`~rlpr.qlambda.LearnConfig`, so code that builds those configs directly gets it too.
``--reading NAME`` (CLI), the web panel's reading choice and ``reading=`` (Gymnasium) select
another.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from rlpr.regions import DEFAULT_NEAR_DEPTH
from sim.config import SimConfig

if TYPE_CHECKING:  # rlpr.qlambda pulls in numba: the CLI lists readings without it
    from rlpr.qlambda import LearnConfig

RayFan = Literal["front", "circle"]
FRONT_FAN = tuple(math.radians(a) for a in (-90, -60, -30, 0, 30, 60, 90))
CIRCLE_FAN = tuple(2 * math.pi * k / 7 for k in range(7))


_SIM = SimConfig()  # the simulator's defaults: the default reading's values


def _sim(name: str) -> Any:
    return getattr(_SIM, name)


def _fan_of(angles: tuple[float, ...]) -> RayFan:
    return "circle" if tuple(round(a, 9) for a in angles) == tuple(
        round(a, 9) for a in CIRCLE_FAN) else "front"


class Reading(BaseModel):
    """One complete reading of the paper's unstated choices (units: m, degrees, steps)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    forward_step: float = Field(_sim("forward_step"), ge=0.10, le=0.25, description="[choice] Distance of the forward action, m.")
    turn_angle_deg: float = Field(round(math.degrees(_sim("turn_angle")), 9), ge=5, le=25, description="[choice] Heading change of a turn, degrees ('a few degrees').")
    turn_forward: float = Field(_sim("turn_forward"), ge=0.02, le=0.10, description="[choice] Forward move of a turn, m ('a small forward movement').")
    distance_noise: float = Field(_sim("distance_noise"), ge=0.01, le=0.10, description="[choice] Std of the travelled distance, relative ('some noise is added to all actions').")
    turn_noise: float = Field(_sim("turn_noise"), ge=0.01, le=0.10, description="[choice] Std of a turn's heading change, relative.")
    heading_noise_deg: float = Field(round(math.degrees(_sim("heading_noise")), 9), ge=0, le=2, description="[choice] Std of an extra heading error of every action, degrees.")
    near_depth: float = Field(DEFAULT_NEAR_DEPTH, ge=0.25, le=0.75, description="[choice] Depth of R9..R13 beyond the robot's box, m ('immediate vicinity').")
    line_range: float = Field(_sim("line_range"), ge=3, le=8, description="[choice] Range of the line detection's range finder, m.")
    landmark_range: float = Field(_sim("landmark_range"), ge=3, le=8, description="[choice] Range of the landmark scans, m.")
    ray_fan: RayFan = Field(_fan_of(_SIM.ray_angles), description="[choice] The seven scans over the front half-plane (-90..90 deg, 30 deg apart) or the full circle (360/7 deg apart).")
    endpoint_jitter: float = Field(_sim("endpoint_jitter"), ge=0.01, le=0.10, description="[choice] How far the noise model relocates a piece's end points, at most, m.")
    hole_placement: Literal["independent", "separate"] = Field(_sim("hole_placement"), description="[choice] Holes free to overlap, or apart inside the wall.")
    hole_count: Literal["proportional", "per-line"] = Field(_sim("hole_count"), description="[choice] k holes per 5 m of a wall's length, or per wall/line.")
    merge_collinear: bool = Field(_sim("merge_collinear"), description="[choice] Collinear walls joined end to end are one detected line.")
    noise_redraw: Literal["step", "episode"] = Field(_sim("noise_redraw"), description="[choice] Holes drawn every observation or once per episode.")
    step_limit: int = Field(_sim("step_limit"), ge=200, le=1000, description="[choice] Steps after which an episode ends ('a certain number of actions').")
    reward_collision: float = Field(_sim("reward_collision"), ge=-5, le=-0.25, description="[choice] Reward for touching a wall; the goal's is +1 (only the ratio matters).")
    grlpr_step: Literal["split", "each"] = Field("split", description="[choice] GRLPR's two tilings step by alpha / 2 each, or by alpha each.")
    transfer_source_rho: int | None = Field(10, ge=0, le=20, description="[choice] Line noise the tabular source of the Eq. (5) transfer (Fig. 8) is trained with; None: perfect lines.")

    # --- the configs this reading gives ---------------------------------------------------

    def sim(self, **overrides: Any) -> SimConfig:
        """The simulator under this reading; ``overrides`` set the experiment's own fields
        (rho, sigma, prolongation, escape_actions, ...)."""
        values: dict[str, Any] = {
            "forward_step": self.forward_step, "turn_angle": math.radians(self.turn_angle_deg),
            "turn_forward": self.turn_forward, "distance_noise": self.distance_noise,
            "turn_noise": self.turn_noise, "heading_noise": math.radians(self.heading_noise_deg),
            "line_range": self.line_range, "landmark_range": self.landmark_range,
            "ray_angles": CIRCLE_FAN if self.ray_fan == "circle" else FRONT_FAN,
            "endpoint_jitter": self.endpoint_jitter, "hole_placement": self.hole_placement,
            "hole_count": self.hole_count, "merge_collinear": self.merge_collinear,
            "noise_redraw": self.noise_redraw, "step_limit": self.step_limit,
            "reward_collision": self.reward_collision, "reward_goal": 1.0,
        }
        return SimConfig.model_validate({**values, **overrides})

    def learn(self, **overrides: Any) -> LearnConfig:
        """The learner under this reading (the paper's epsilon, alpha, gamma, lambda)."""
        from rlpr.qlambda import LearnConfig

        return LearnConfig.model_validate({"grlpr_step": self.grlpr_step, **overrides})

    def changes(self, base: Reading | None = None) -> dict[str, Any]:
        """The fields where this reading differs from ``base`` (default: the default reading)."""
        other = (base or get_reading(DEFAULT_READING)).model_dump()
        return {k: v for k, v in self.model_dump().items() if other[k] != v}


FIRST_GUESS = Reading(
    forward_step=0.15, turn_angle_deg=10.0, turn_forward=0.05, distance_noise=0.05,
    turn_noise=0.05, heading_noise_deg=1.0, near_depth=0.5, line_range=4.0, landmark_range=4.0,
    ray_fan="front", endpoint_jitter=0.05, hole_placement="independent",
    hole_count="proportional", merge_collinear=False, noise_redraw="step", step_limit=400,
    reward_collision=-1.0, grlpr_step="split", transfer_source_rho=None,
)
"""The values chosen once, by guess, when the simulator was first written."""

CALIBRATED = Reading(
    forward_step=0.221, turn_angle_deg=19.66, turn_forward=0.062, distance_noise=0.057,
    turn_noise=0.053, heading_noise_deg=1.61, near_depth=0.7, line_range=3.31,
    landmark_range=4.5, ray_fan="front", endpoint_jitter=0.022, hole_placement="separate",
    hole_count="proportional", merge_collinear=True, noise_redraw="episode", step_limit=704,
    reward_collision=-1.34, grlpr_step="split", transfer_source_rho=10,
)
"""The reading the calibration study chose by its protocol (``random-05`` of the study;
docs/results/calibration/README.md): the default."""

READINGS: dict[str, Reading] = {"calibrated": CALIBRATED, "first-guess": FIRST_GUESS}
DEFAULT_READING = "calibrated"
"""The reading the configs' defaults are (a test checks that they agree)."""


def reading_names() -> list[str]:
    return list(READINGS)


def get_reading(name: str) -> Reading:
    """The named reading; ValueError naming the known ones for any other name."""
    try:
        return READINGS[name]
    except KeyError:
        raise ValueError(f"unknown reading {name!r}: expected one of "
                         f"{', '.join(READINGS)}") from None


def reading_of(sim: SimConfig, near_depth: float, learn: LearnConfig,
               transfer_source_rho: int | None = None) -> Reading:
    """The reading a set of configs follows (ValueError if a value is outside the space)."""
    return Reading(
        forward_step=sim.forward_step, turn_angle_deg=round(math.degrees(sim.turn_angle), 9),
        turn_forward=sim.turn_forward, distance_noise=sim.distance_noise,
        turn_noise=sim.turn_noise, heading_noise_deg=round(math.degrees(sim.heading_noise), 9),
        near_depth=near_depth, line_range=sim.line_range, landmark_range=sim.landmark_range,
        ray_fan=_fan_of(sim.ray_angles), endpoint_jitter=sim.endpoint_jitter,
        hole_placement=sim.hole_placement, hole_count=sim.hole_count,
        merge_collinear=sim.merge_collinear, noise_redraw=sim.noise_redraw,
        step_limit=sim.step_limit, reward_collision=sim.reward_collision,
        grlpr_step=learn.grlpr_step, transfer_source_rho=transfer_source_rho,
    )


def reading_name(sim: SimConfig, near_depth: float, learn: LearnConfig) -> str | None:
    """The name of the reading these configs follow (whatever the source noise), or None when
    they follow none of the named ones."""
    try:
        found = reading_of(sim, near_depth, learn).model_dump(exclude={"transfer_source_rho"})
    except ValueError:
        return None
    for name, reading in READINGS.items():
        if reading.model_dump(exclude={"transfer_source_rho"}) == found:
            return name
    return None
