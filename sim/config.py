"""Every parameter of the simulator in one typed, documented config.

Defaults follow ``shared/notes/rlpr-from-the-paper.md``. Where the paper is silent the value
is *our* choice; each such field says so with ``[choice]`` in its description: with its range
and the value the calibration study put it at (``docs/results/calibration/``; the default is
the study's reading ``calibrated``, ``rlpr/readings.py``) where the study varied it, or
"not calibrated" and why where it did not. Units are metres, radians and simulation steps
throughout.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

FORWARD, TURN_LEFT, TURN_RIGHT, SPIN, BACK_UP = 0, 1, 2, 3, 4
ACTION_NAMES = ("forward", "left", "right", "spin", "back up")
"""Names of the actions by index. The paper's three come first; the escape actions
(Section 5.3) exist only when :attr:`SimConfig.escape_actions` is on."""

# Episode status codes returned by the kernels.
RUNNING, GOAL, COLLISION, TIMEOUT = 0, 1, 2, 3
STATUS_NAMES = ("running", "goal", "collision", "timeout")


def _default_ray_angles() -> tuple[float, ...]:
    return tuple(math.radians(a) for a in (-90, -60, -30, 0, 30, 60, 90))


class SimConfig(BaseModel):
    """The simulator: robot, actions and their noise, sensors and their noise, rewards."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    # --- robot and actions -------------------------------------------------------------
    robot_radius: float = Field(0.25, gt=0, le=5, description="[paper] Robot disc radius, m (diameter 0.5 m).")
    forward_step: float = Field(0.221, gt=0, le=2, description="[choice; range 0.10-0.25 m; calibrated 0.221, first guess 0.15] Distance of the forward action, m.")
    turn_angle: float = Field(math.radians(19.66), gt=0, le=math.pi / 2, description="[choice; range 5-25 deg; calibrated 19.66 deg, first guess 10 deg] Heading change of the turn actions, rad.")
    turn_forward: float = Field(0.062, ge=0, le=2, description="[choice; range 0.02-0.10 m; calibrated 0.062, first guess 0.05] Forward move that comes with a turn, m.")
    distance_noise: float = Field(0.057, ge=0, le=1, description="[choice; range 0.01-0.10; calibrated 0.057, first guess 0.05] Std of the travelled distance, as a fraction of the nominal distance.")
    turn_noise: float = Field(0.053, ge=0, le=1, description="[choice; range 0.01-0.10; calibrated 0.053, first guess 0.05] Std of the heading change, as a fraction of the nominal turn.")
    heading_noise: float = Field(math.radians(1.61), ge=0, le=0.5, description="[choice; range 0-2 deg; calibrated 1.61 deg, first guess 1 deg] Std of an extra heading error added to every action, rad.")
    escape_actions: bool = Field(False, description="[paper, Sect. 5.3] Add 'spin' (turn on the spot) and 'back up' actions.")
    spin_angle: float = Field(math.radians(30), gt=0, le=math.pi, description="[choice, not calibrated: the escape actions are off in the paper's experiments and in the study] Heading change of the spin escape action (to the left), rad.")
    back_up_step: float = Field(0.1, gt=0, le=1, description="[choice, not calibrated: the escape actions are off in the paper's experiments and in the study] Distance of the back-up escape action, m.")

    # --- rewards and episode end -------------------------------------------------------
    reward_goal: float = Field(1.0, description="[choice, not calibrated: fixed at +1; the study varies reward_collision, and only their ratio matters to Q-learning from zero] Reward for reaching the goal region (the paper: positive).")
    reward_collision: float = Field(-1.34, description="[choice; range -5 to -0.25 (the goal's +1 fixed); calibrated -1.34, first guess -1] Reward for touching a wall (the paper: negative).")
    reward_step: float = Field(0.0, description="[choice, not calibrated: the paper names only the goal's and a collision's reward] Reward of every other step.")
    reward_spin: float = Field(-0.05, description="[choice, not calibrated: the escape actions are off in the paper's experiments and in the study] Reward of the spin escape action.")
    reward_back_up: float = Field(-0.05, description="[choice, not calibrated: the escape actions are off in the paper's experiments and in the study] Reward of the back-up escape action.")
    start_clearance: float = Field(0.1, ge=0, le=5, description="[choice, not calibrated: where episodes start, not how the robot or its sensors work] Random starts keep at least robot_radius + this from every wall, m.")
    step_limit: int = Field(704, ge=1, le=100_000, description="[choice; range 200-1000; calibrated 704, first guess 400] Steps after which an episode is truncated.")

    # --- landmark scans ----------------------------------------------------------------
    ray_angles: tuple[float, ...] = Field(default_factory=_default_ray_angles, min_length=1, max_length=7 * 8, description="[paper: 7 scans; choice; range front (-90..90 deg, 30 deg apart) or circle (360/7 deg apart); calibrated front, first guess front] Landmark scan angles relative to the heading, rad, positive to the left.")
    landmark_range: float = Field(4.5, gt=0, le=100, description="[choice; range 3-8 m; calibrated 4.5, first guess 4] Range of the landmark scans, m.")
    sigma: float = Field(1.0, ge=0, le=1, description="[paper] Landmark reliability: each scan is correct with probability sigma, else reports no landmark.")

    # --- line detection ----------------------------------------------------------------
    line_range: float = Field(3.31, gt=0, le=100, description="[choice; range 3-8 m; calibrated 3.31, first guess 4] Range of the laser range finder that line detection sees, m.")
    rho: int | None = Field(None, ge=0, le=100, description="[paper] Line noise level; None is perfect line detection. k in {0..rho+1} holes per 5 m of wall ([choice] of the range, see notes).")
    hole_width: float = Field(0.2, gt=0, le=5, description="[paper] Width of one hole, m.")
    hole_unit_length: float = Field(5.0, gt=0, le=100, description="[paper] Wall length that gets k holes, m; longer or shorter walls get proportionally more or fewer.")
    endpoint_jitter: float = Field(0.022, ge=0, le=1, description="[choice; range 0.01-0.10 m; calibrated 0.022, first guess 0.05] Endpoints of noisy pieces move up to this far in a random direction, m.")
    prolongation: float = Field(0.0, ge=0, le=1, description="[paper: 'a few centimetres'] Each detected piece is lengthened by this at both ends, m. The paper's trick uses 0.05 ([choice]).")
    noise_redraw: Literal["step", "episode"] = Field("episode", description="[choice; range step, episode; calibrated 'episode', first guess 'step'] Draw the holes anew every observation ('step') or once per episode ('episode'). Endpoint jitter is always drawn per observation.")
    hole_count: Literal["proportional", "per-line"] = Field("proportional", description="[choice; range proportional, per-line; calibrated 'proportional', first guess 'proportional'] k holes per hole_unit_length of a wall's length ('proportional', stochastic rounding) or k holes per wall or line whatever its length ('per-line'). The paper: k holes 'into each line segment l of a length of 5 meters'.")
    hole_placement: Literal["independent", "separate"] = Field("separate", description="[choice; range independent, separate; only separate gives the paper's mean number of pieces; calibrated 'separate', first guess 'independent'] Hole centres uniform along the wall, free to overlap and to reach past an end ('independent'), or holes inside the wall and apart from each other, so n holes always give n + 1 pieces ('separate').")
    merge_collinear: bool = Field(True, description="[choice; range False, True; calibrated True, first guess False] Line detection sees collinear walls that touch end to end as one line, and the noise applies to that line: a range finder knows nothing of landmark ids (sim/lines.py). Off: every wall is its own line.")
    max_lines: int = Field(1024, ge=16, le=65536, description="Capacity of the detected-line buffer; lines beyond it are dropped.")

    @property
    def num_actions(self) -> int:
        return 5 if self.escape_actions else 3

    @property
    def num_rays(self) -> int:
        return len(self.ray_angles)

    def kernel_params(self) -> SimParams:
        """The plain, numba-friendly view of this config."""
        return SimParams(
            robot_radius=self.robot_radius,
            forward_step=self.forward_step,
            turn_angle=self.turn_angle,
            turn_forward=self.turn_forward,
            distance_noise=self.distance_noise,
            turn_noise=self.turn_noise,
            heading_noise=self.heading_noise,
            num_actions=self.num_actions,
            spin_angle=self.spin_angle,
            back_up_step=self.back_up_step,
            reward_goal=self.reward_goal,
            reward_collision=self.reward_collision,
            reward_step=self.reward_step,
            reward_spin=self.reward_spin,
            reward_back_up=self.reward_back_up,
            start_clearance=self.start_clearance,
            step_limit=self.step_limit,
            ray_angles=np.asarray(self.ray_angles, dtype=np.float64),
            landmark_range=self.landmark_range,
            sigma=self.sigma,
            line_range=self.line_range,
            rho=-1 if self.rho is None else self.rho,
            hole_width=self.hole_width,
            hole_unit_length=self.hole_unit_length,
            endpoint_jitter=self.endpoint_jitter,
            prolongation=self.prolongation,
            redraw_per_step=self.noise_redraw == "step",
            holes_per_line=self.hole_count == "per-line",
            holes_separate=self.hole_placement == "separate",
            merge_collinear=self.merge_collinear,
            max_lines=self.max_lines,
        )


class SimParams(NamedTuple):
    """:class:`SimConfig` as a numba-typed named tuple (``rho = -1`` is perfect detection)."""

    robot_radius: float
    forward_step: float
    turn_angle: float
    turn_forward: float
    distance_noise: float
    turn_noise: float
    heading_noise: float
    num_actions: int
    spin_angle: float
    back_up_step: float
    reward_goal: float
    reward_collision: float
    reward_step: float
    reward_spin: float
    reward_back_up: float
    start_clearance: float
    step_limit: int
    ray_angles: np.ndarray
    landmark_range: float
    sigma: float
    line_range: float
    rho: int
    hole_width: float
    hole_unit_length: float
    endpoint_jitter: float
    prolongation: float
    redraw_per_step: bool
    holes_per_line: bool
    holes_separate: bool
    merge_collinear: bool
    max_lines: int
