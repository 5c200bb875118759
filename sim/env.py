"""A Gymnasium environment: the robot in an office world, raw sensing (:class:`RLPRNavEnv`).

The registered id ``RLPRLab/Office-v0`` lives in ``rlpr/env.py`` (it adds the RLPR
observation, which needs ``rlpr``; ``sim`` never imports ``rlpr``, not even by an entry-point
string), so::

    import gymnasium
    import rlpr.env  # noqa: F401  (registers RLPRLab/Office-v0)

    env = gymnasium.make("RLPRLab/Office-v0", render_mode="rgb_array")
    obs, info = env.reset(seed=0)

``RLPRNavEnv("office")`` also works on its own, without any registration.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces
from matplotlib.path import Path as PolygonPath

from sim.config import COLLISION, GOAL, STATUS_NAMES, TIMEOUT, SimConfig
from sim.loading import load_world
from sim.simulator import Simulator
from sim.world import World

Observation = dict[str, Any]

_BACKGROUND = np.array([255, 255, 255], np.uint8)
_GOAL = np.array([190, 235, 190], np.uint8)
_WALL = np.array([30, 30, 30], np.uint8)
_LINE = np.array([220, 40, 40], np.uint8)
_RAY = np.array([170, 170, 220], np.uint8)
_ROBOT = np.array([40, 90, 220], np.uint8)


class RLPRNavEnv(gymnasium.Env[Observation, np.int64]):
    """A disc robot navigating an office world to a goal region, as in Frommberger's paper.

    ## Description
    The robot (a disc of ``config.robot_radius``) drives through a 2D world of walls. It
    perceives the landmark ids of the walls hit by ``config.num_rays`` scans and the line
    segments a laser range finder detects (with the paper's rho noise, prolongation and
    landmark reliability sigma when configured). Reaching the goal region ends the episode
    with a positive reward, touching a wall with a negative one. The observation is raw: the
    RLPR encoding is built on top of it by ``rlpr/``.

    ## Action Space
    ``Discrete(3)``: 0 forward, 1 turn left (with a small forward move), 2 turn right; with
    ``config.escape_actions`` ``Discrete(5)`` adds 3 spin on the spot and 4 back up. All
    actions are noisy (see :class:`~sim.config.SimConfig`).

    ## Observation Space
    ``Dict`` with
    - ``landmarks``: ``MultiDiscrete([max_id + 2] * num_rays)``, per scan 0 for no landmark
      (nothing in range, no landmark information, or lost to sigma), else landmark id + 1;
    - ``lines``: ``Box(-b, b, (max_lines, 4), float64)``, detected segments
      ``(x0, y0, x1, y1)`` in the robot frame (+y along the heading, +x to the right), metres,
      zero rows after the first ``num_lines``; ``b`` = line range + jitter + prolongation;
    - ``num_lines``: ``Discrete(max_lines + 1)``, how many rows of ``lines`` are detections.

    ## Rewards
    ``config.reward_goal`` (+1) on reaching the goal, ``config.reward_collision`` (-1) on
    touching a wall, ``config.reward_step`` (0) otherwise; the escape actions earn
    ``config.reward_spin`` / ``config.reward_back_up``.

    ## Episode End
    Terminated on reaching the goal or on a collision (``info["status"]`` is ``"goal"`` or
    ``"collision"``); truncated after ``config.step_limit`` steps (``"timeout"``).

    ## Arguments
    - ``world``: a shipped world's name (``"office"``, ``"floor"``, ...), a path to a world
      file, or a :class:`~sim.world.World`;
    - ``config``: a :class:`~sim.config.SimConfig` (default: the paper's settings);
    - ``render_mode``: ``None`` or ``"rgb_array"`` (a top-down image of walls, goal, robot,
      landmark scans and detected lines);
    - ``render_width``: width of the rendered image in pixels.

    ``reset(seed=...)`` seeds the one Generator all randomness comes from (same seed and
    actions, same episode); ``reset(options={"pose": (x, y, theta)})`` starts at a given pose
    instead of a random start. ``info`` holds ``status`` and ``pose`` (x, y, theta).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012 - Gymnasium API

    def __init__(
        self,
        world: str | World = "office",
        config: SimConfig | None = None,
        render_mode: str | None = None,
        render_width: int = 480,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.world = world if isinstance(world, World) else load_world(world)
        self.config = config or SimConfig()
        self.render_mode = render_mode
        self._sim = Simulator(self.world, self.config)
        self._sim.rng = self.np_random
        c = self.config
        ids = [w.landmark for w in self.world.walls if w.landmark is not None]
        max_id = max(ids) if self.world.landmarks and ids else -1
        bound = c.line_range + c.endpoint_jitter + c.prolongation + 1e-6
        self.action_space = spaces.Discrete(c.num_actions)
        self.observation_space = spaces.Dict({
            "landmarks": spaces.MultiDiscrete(np.full(c.num_rays, max_id + 2, np.int64)),
            "lines": spaces.Box(-bound, bound, (c.max_lines, 4), np.float64),
            "num_lines": spaces.Discrete(c.max_lines + 1),
        })
        self._canvas = _Canvas(self.world, render_width) if render_mode else None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        super().reset(seed=seed)
        self._sim.rng = self.np_random
        pose = (options or {}).get("pose")
        if pose is None:
            self._sim.reset()
        else:
            x, y, theta = (float(v) for v in pose)
            self._sim.reset((x, y, theta))
        return self._observation(), self._info()

    def step(self, action: np.int64 | int) -> tuple[Observation, SupportsFloat, bool, bool,
                                                     dict[str, Any]]:
        result = self._sim.step(int(action))
        terminated = result.status in (GOAL, COLLISION)
        truncated = result.status == TIMEOUT
        return self._observation(), result.reward, terminated, truncated, self._info()

    def render(self) -> np.ndarray | None:
        if self._canvas is None:
            return None
        return self._canvas.draw(self._sim)

    def _observation(self) -> Observation:
        buffers, n = self._sim.buffers, self._sim.num_lines
        lines = np.zeros((self.config.max_lines, 4), np.float64)
        lines[:n] = buffers.lines[:n]
        return {"landmarks": buffers.landmarks + 1, "lines": lines, "num_lines": n}

    def _info(self) -> dict[str, Any]:
        x, y, theta = (float(v) for v in self._sim.pose)
        return {"status": STATUS_NAMES[self._sim.status], "pose": (x, y, theta),
                "steps": self._sim.steps}


class _Canvas:
    """A tiny rasteriser: the world's static layer once, then lines and robot per frame."""

    def __init__(self, world: World, width: int) -> None:
        b = world.bounds
        margin = 0.02 * max(b.xmax - b.xmin, b.ymax - b.ymin)
        self.origin = (b.xmin - margin, b.ymin - margin)
        self.scale = (width - 1) / (b.xmax - b.xmin + 2 * margin)
        height = round((b.ymax - b.ymin + 2 * margin) * self.scale) + 1
        self.base = np.empty((height, width, 3), np.uint8)
        self.base[:] = _BACKGROUND
        cols, rows = np.meshgrid(np.arange(width), np.arange(height))
        centres = np.stack([cols.ravel(), rows.ravel()], axis=1)
        goal = self.to_pixels(np.asarray(world.goal, np.float64))
        self.base[PolygonPath(goal).contains_points(centres).reshape(height, width)] = _GOAL
        self.pixels = centres.reshape(height, width, 2)
        for wall in world.walls:
            self.segment(self.base, np.array([*wall.start, *wall.end]), _WALL, 2)

    def to_pixels(self, points: np.ndarray) -> np.ndarray:
        """World points (n, 2) to (column, row) pixel coordinates (row 0 at the top)."""
        col = (points[:, 0] - self.origin[0]) * self.scale
        row = self.base.shape[0] - 1 - (points[:, 1] - self.origin[1]) * self.scale
        return np.stack([col, row], axis=1)

    def segment(self, image: np.ndarray, segment: np.ndarray, color: np.ndarray,
                thickness: int = 1) -> None:
        ends = self.to_pixels(segment.reshape(2, 2))
        count = int(np.abs(ends[1] - ends[0]).max()) + 2
        points = np.linspace(ends[0], ends[1], count).round().astype(int)
        height, width = image.shape[:2]
        for dc in range(thickness):
            for dr in range(thickness):
                c, r = points[:, 0] + dc, points[:, 1] + dr
                keep = (c >= 0) & (c < width) & (r >= 0) & (r < height)
                image[r[keep], c[keep]] = color

    def draw(self, sim: Simulator) -> np.ndarray:
        image = self.base.copy()
        obs = sim.observe()
        x, y, theta = sim.pose
        for end in obs.ray_ends:
            self.segment(image, np.array([x, y, *end]), _RAY)
        for line in obs.lines_world:
            self.segment(image, line, _LINE, 2)
        centre = self.to_pixels(np.array([[x, y]]))[0]
        radius = sim.config.robot_radius * self.scale
        disc = ((self.pixels - centre) ** 2).sum(axis=2) <= radius * radius
        image[disc] = _ROBOT
        heading = np.array([x, y, x + 2 * sim.config.robot_radius * np.cos(theta),
                            y + 2 * sim.config.robot_radius * np.sin(theta)])
        self.segment(image, heading, _WALL, 2)
        return image

