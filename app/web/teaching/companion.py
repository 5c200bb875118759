"""A second robot next to the session's: another policy in the same world, to compare two
transfers side by side (the demo "ad-hoc GRLPR next to Eq. (5)", lesson 5).

The companion is a :class:`app.web.session.exploring_agent.ExploringAgent` in test mode (greedy, no
learning) driven by a shipped demo policy. It takes as many steps as the session took since the last
frame (at most :data:`MAX_STEPS_PER_FRAME`, so flat out it falls behind rather than slowing
the session), in the session thread, inside the session's frame; a new world or noise level
of the session is its too. It is drawn orange, with its own trail, and both robots' episodes
are tallied in the panel.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import viser

from app.web.scene.nodes import set_pose, set_props
from app.web.scene.world_scene import line_colour, robot_wxyz, trail_segments
from app.web.session.exploring_agent import ExploringAgent
from app.web.session.session_reading import learn_under, sim_under
from app.web.session.session_state import Frame
from app.web.session.world_view import WorldView
from rlpr.evaluation import LoadedPolicy
from rlpr.qlambda import LearnConfig
from rlpr.readings import get_reading
from sim.config import COLLISION, GOAL, SimConfig

MAX_STEPS_PER_FRAME = 20
COMPANION_COLOUR = (235, 130, 20)
_Z = 0.055


@dataclass
class Tally:
    episodes: int = 0
    goals: int = 0
    collisions: int = 0

    def text(self) -> str:
        return (f"{self.collisions} collisions, {self.goals} goals in {self.episodes} "
                "finished episodes")


class Companion:
    """The orange robot of one session's scene."""

    def __init__(self, scene: viser.SceneApi, policies: Callable[[str], LoadedPolicy],
                 readout: viser.GuiMarkdownHandle, seed: int = 7,
                 readings: Callable[[str], str | None] | None = None) -> None:
        """``readings(name)``: the reading policy ``name`` was trained under; the companion
        simulates and sees under it, with the session's noise (None, or no ``readings``:
        the session's reading)."""
        self._scene = scene
        self._policies = policies
        self._readings = readings
        self._readout = readout
        self._seed = seed
        self._lock = threading.Lock()
        self._wanted: str | None = None
        self._name: str | None = None
        self._agent: ExploringAgent | None = None
        self._key: tuple[object, ...] = ()
        self._last_total = 0
        self._trail: list[tuple[float, float]] = []
        self.tally = Tally()
        self._main = Tally()
        self._main_start = (0, 0, 0)
        self._nodes: list[viser.SceneNodeHandle] = []
        self._frame: viser.FrameHandle | None = None
        self._trail_node: viser.LineSegmentsHandle | None = None

    @property
    def name(self) -> str | None:
        with self._lock:
            return self._wanted

    def set_policy(self, name: str | None) -> None:
        """Drive the companion with demo policy ``name`` from the next frame on (None:
        no companion). ValueError for an unknown policy."""
        if name is not None:
            self._policies(name)  # fails here, in the caller's thread, if it cannot load
        with self._lock:
            self._wanted = name
            self._key = ()  # rebuilt on the next frame

    # --- in the session thread, inside its frame ----------------------------------------
    def show(self, frame: Frame) -> None:
        with self._lock:
            wanted, key = self._wanted, self._key
        if wanted is None:
            self._drop()
            return
        now = (wanted, frame.world.name, frame.state.sim)
        if now != key:
            self._start(wanted, frame.world, frame.state.sim, frame)
            with self._lock:
                self._key = now
        self._advance(frame)
        self._draw(frame)

    def _start(self, name: str, world: WorldView, sim: SimConfig, frame: Frame) -> None:
        loaded = self._policies(name)
        own = self._readings(name) if self._readings is not None else None
        reading = get_reading(own or frame.state.reading)
        learn = learn_under(reading, LearnConfig(grlpr=loaded.grlpr))
        self._seed += 1
        agent = ExploringAgent(world.world, sim_under(reading, sim), learn,
                               variant=loaded.variant,  # type: ignore[arg-type]
                               near_depth=reading.near_depth, seed=self._seed,
                               table=loaded.table)
        agent.learning = False
        agent.start_episode()
        self._agent, self._name = agent, name
        self._trail = [self._xy()]
        self.tally = Tally()
        state = frame.state
        self._main = Tally()
        self._main_start = (state.episode, state.goals, state.collisions)
        self._last_total = state.total_steps
        if self._frame is None:
            self._build()

    def _xy(self) -> tuple[float, float]:
        assert self._agent is not None
        return float(self._agent.sim.pose[0]), float(self._agent.sim.pose[1])

    def _advance(self, frame: Frame) -> None:
        agent = self._agent
        assert agent is not None
        due = max(0, frame.state.total_steps - self._last_total)
        self._last_total = frame.state.total_steps
        left = min(due, MAX_STEPS_PER_FRAME)
        while left > 0:
            if not agent.episode_open:
                agent.start_episode()
                self._trail = [self._xy()]
            burst = agent.run(left)  # the steps of one episode in one compiled call
            left -= burst.taken
            self._trail.extend(map(tuple, burst.after.tolist()))
            if not agent.episode_open:
                self.tally.episodes += 1
                self.tally.goals += burst.last.status == GOAL
                self.tally.collisions += burst.last.status == COLLISION
        del self._trail[:-2000]
        state = frame.state
        episode, goals, collisions = self._main_start
        finished = state.episode - episode - (state.status == "running")
        self._main = Tally(max(finished, 0), state.goals - goals, state.collisions - collisions)

    def _build(self) -> None:
        scene = self._scene
        self._frame = scene.add_frame("/live/companion", show_axes=False)
        body = scene.add_cylinder("/live/companion/body", radius=0.25, height=0.04,
                                  color=COMPANION_COLOUR, position=(0.0, 0.0, _Z),
                                  cast_shadow=False, receive_shadow=False)
        tip = np.array([[[0.0, 0.0, _Z + 0.03], [0.0, 0.33, _Z + 0.03]]], np.float32)
        heading = scene.add_line_segments("/live/companion/heading", tip, line_colour((120, 50, 0)),
                                          thickness=0.06)
        self._trail_node = scene.add_line_segments(
            "/live/companion_trail", np.zeros((1, 2, 3), np.float32), line_colour(COMPANION_COLOUR),
            thickness=0.03, visible=False)
        del body, heading  # removed with their parent frame
        self._nodes = [self._frame, self._trail_node]

    def _draw(self, frame: Frame) -> None:
        agent = self._agent
        if agent is None or self._frame is None or self._trail_node is None:
            return
        x, y, theta = (float(v) for v in agent.sim.pose)
        set_pose(self._frame, (x, y, 0.0), robot_wxyz(theta))
        segments = trail_segments(np.asarray(self._trail), 0.02)
        if len(segments):
            set_props(self._trail_node, points=segments)
        self._trail_node.visible = bool(len(segments))
        text = (f"**Two robots in {frame.world.name}** · dark (the session's policy, "
                f"{frame.state.policy}): {self._main.text()} · **orange** ({self._name}, "
                f"greedy): {self.tally.text()}")
        if self._readout.content != text:
            self._readout.content = text

    def _drop(self) -> None:
        if self._agent is None and not self._nodes:
            return
        for node in self._nodes:
            node.remove()
        self._nodes, self._frame, self._trail_node, self._agent = [], None, None, None
        self._readout.content = ""

    def remove(self) -> None:
        with self._lock:
            self._wanted = None
        self._drop()
