"""How a demo or a lesson step sets the scene up: :class:`Setup` (docs/lessons.md).

Every field is optional: what a setup leaves out stays as it is. A lesson file writes the
same fields in TOML (``[steps.scene]``); they are validated here, so a broken file gets a
message naming the field, what was expected and what was found.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from rlpr.regions import Variant

NEW_LEARNER = "new"
"""``policy = "new"``: an empty learner (``variant`` and ``grlpr`` say which)."""


class Noise(BaseModel):
    """Line and landmark noise (Section 4): all three are set together."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    rho: int | None = Field(None, ge=0, le=40, description="holes per 5 m of wall: k in "
                            "0..rho+1; leave out (or null) for perfect lines")
    prolongation: float = Field(0.0, ge=0, le=0.2, description="m added at both ends of "
                                "every detected piece")
    sigma: float = Field(1.0, ge=0, le=1, description="probability that a landmark scan is "
                         "correct")


class Views(BaseModel):
    """The teaching views: all set together."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    regions: bool = True
    labels: bool = True
    q_map: bool = False
    q_map_heading: float = Field(90.0, ge=-180, le=180, description="degrees")
    traces: bool = False


class Setup(BaseModel):
    """What a demo or a lesson step puts on screen before it asks its question."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    world: str | None = Field(None, description="a shipped world or one of DATA_DIR/worlds")
    noise: Noise | None = None
    policy: str | None = Field(None, description="a shipped demo policy (rlpr-lab demo "
                               "list) or 'new' (an empty learner)")
    variant: Variant | None = Field(None, description="for policy = 'new': eq1 or split")
    grlpr: bool | None = Field(None, description="for policy = 'new': GRLPR or tabular")
    learning: bool | None = Field(None, description="learn mode (true) or greedy test mode")
    pose: tuple[float, float, float] | None = Field(
        None, description="a new episode from x, y (m) heading (degrees, 0 = +x, "
        "counter-clockwise)")
    speed: float | Literal["max"] | None = Field(
        None, description="steps per second while playing, or 'max'")
    play: bool | None = Field(None, description="true: play; false: pause")
    views: Views | None = None
    explain_bit: int | Literal["off"] | None = Field(
        None, description="the bit 'Explain bit' shows (its regions outlined, the pieces "
        "that set it), or 'off'")
    freeze_noise: bool | None = None
    tau_prime: Literal["piece", "wall"] | None = Field(
        None, description="tau' as in the paper's Eq. (1) ('piece'), or by wall identity "
        "('wall': a what-if, not the paper's; rlpr-lab reproduce eq5-cause)")
    hand_learning: bool | None = Field(None, description="'Learn from my steps': the "
                                       "person's own steps update Q")
    companion: str | None = Field(None, description="a second robot driven by this shipped "
                                  "demo policy in the same world, or 'none'")
    background_training: int | None = Field(None, ge=100, le=100_000, description="episodes "
                                            "to train a copy of the table in the background")

    @field_validator("speed")
    @classmethod
    def _speed(cls, speed: float | str | None) -> float | str | None:
        if isinstance(speed, float | int) and not 0.1 <= speed <= 1000:
            raise ValueError(f"expected 0.1 .. 1000 steps/s or 'max', found {speed}")
        return speed

    @field_validator("explain_bit")
    @classmethod
    def _bit(cls, bit: int | str | None) -> int | str | None:
        if isinstance(bit, int) and not 0 <= bit <= 12:
            raise ValueError(f"expected a bit 0..10 (eq1) or 0..12 (split) or 'off', "
                             f"found {bit}")
        return bit

    @field_validator("pose")
    @classmethod
    def _pose(cls, pose: tuple[float, float, float] | None) -> tuple[float, float, float] | None:
        if pose is not None and not all(math.isfinite(v) for v in pose):
            raise ValueError("expected three finite numbers [x, y, heading in degrees]")
        return pose

    def pose_radians(self) -> tuple[float, float, float] | None:
        if self.pose is None:
            return None
        x, y, degrees = self.pose
        return x, y, math.radians(degrees)

    def speed_steps(self) -> float | None:
        """Steps per second (None: as fast as possible); only when ``speed`` is set."""
        return None if self.speed == "max" else float(self.speed)  # type: ignore[arg-type]
