"""RLPR Lab simulator: worlds, robot, sensors, noise, Gymnasium env. Knows nothing of learning.

The names a simulator user needs, importable from ``sim`` itself::

    from sim import FORWARD, SimConfig, Simulator, load_world

    world = load_world("office")  # a shipped world by name, or a world file's path
    robot = Simulator(world, SimConfig(rho=2), seed=0)
    robot.reset()  # a random collision-free pose of the start regions
    result = robot.step(FORWARD)  # StepResult: reward, status (RUNNING, GOAL, ...)
    seen = robot.observe()  # Observation: landmark scans and detected line segments

The modules behind them: :mod:`sim.loading` (world files), :mod:`sim.world` (the world
model), :mod:`sim.config` (every parameter, the action and status ids), :mod:`sim.simulator`.
The Gymnasium env is :class:`sim.env.RLPRNavEnv`; it is not imported here, since it needs
gymnasium and matplotlib, which a simulator user may not want to load.
"""

from sim.config import (
    ACTION_NAMES,
    BACK_UP,
    COLLISION,
    FORWARD,
    GOAL,
    RUNNING,
    SPIN,
    STATUS_NAMES,
    TIMEOUT,
    TURN_LEFT,
    TURN_RIGHT,
    SimConfig,
)
from sim.loading import WorldError, list_worlds, load_world, parse_world
from sim.simulator import Observation, Simulator, StepResult
from sim.world import Bounds, Pose, Wall, World

__all__ = [
    "ACTION_NAMES",
    "BACK_UP",
    "COLLISION",
    "FORWARD",
    "GOAL",
    "RUNNING",
    "SPIN",
    "STATUS_NAMES",
    "TIMEOUT",
    "TURN_LEFT",
    "TURN_RIGHT",
    "Bounds",
    "Observation",
    "Pose",
    "SimConfig",
    "Simulator",
    "StepResult",
    "Wall",
    "World",
    "WorldError",
    "list_worlds",
    "load_world",
    "parse_world",
]
