"""What one session looks like on one scene and one panel: :class:`SessionView`.

The scene part (world, robot, perception, RLPR regions, teaching views) and the read-only
panel (status, psi, Q bars, learning numbers, legend, learning curve, transfer result) are
updated together from a :class:`~app.web.session.Frame`, inside one ``atomic()`` batch. Only
what changed is sent.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass

import numpy as np
import viser

from app.web.controller import CurvePoint, TrainingListener, TransferResult
from app.web.overlays import MapQuantity, PerceptionView, QMapView, RegionsView, TraceView
from app.web.panels import bits_html, learning_markdown, legend_html, q_bars_html
from app.web.scene import RobotPose, WorldScene
from app.web.session import Frame, SessionState
from app.web.worlds import WorldView
from sim.config import SimConfig


def status_markdown(state: SessionState) -> str:
    x, y, theta = state.pose
    note = " · *placeholder world*" if state.world_source == "placeholder" else ""
    sim = state.sim
    noise = "perfect lines ·" if sim.rho is None else f"rho {sim.rho} ·"
    speed = ("as fast as possible" if state.steps_per_second is None
             else f"{state.steps_per_second:g} steps/s")
    return (
        f"**{state.world}** · episode {state.episode} · step {state.steps} · "
        f"**{state.status}** · return {state.episode_return:+.2f}  \n"
        f"pose ({x:.2f}, {y:.2f}, {theta:+.2f} rad) · "
        f"{'playing' if state.playing else 'paused'} at {speed}{note}  \n"
        f"noise: {noise} prolongation {sim.prolongation:.2f} m · sigma {sim.sigma:.2f}  \n"
        f"policy: {state.policy} · goals {state.goals} · collisions {state.collisions} · "
        f"{state.detected_lines} detected pieces"
    )


@dataclass
class ViewOptions:
    """Client-side choices (no session work): set from GUI callbacks, read per frame."""

    regions: bool = True
    region_labels: bool = True
    q_map_quantity: MapQuantity = "greedy action"


class InfoPanel(TrainingListener):
    """The read-only part of the side panel."""

    def __init__(self, gui: viser.GuiApi, world: WorldView, config: SimConfig,
                 *, order: float = 0.5) -> None:
        self._last: dict[str, str] = {}
        self._lock = threading.Lock()
        self._folder = gui.add_folder("What the robot sees", order=order)
        with self._folder:
            self.status = gui.add_markdown("connecting…")
            self.bits = gui.add_html("")
            self.q_bars = gui.add_html("")
            self.learning = gui.add_markdown("")
        self._legend_folder = gui.add_folder("Legend", order=order + 0.1,
                                             expand_by_default=False)
        with self._legend_folder:
            self.legend = gui.add_html(legend_html(world.arrays.landmarks, config.num_actions))
        self._curve_folder = gui.add_folder("Learning curve", order=order + 0.2)
        with self._curve_folder:
            self.progress = gui.add_progress_bar(0.0, visible=False)
            self.training = gui.add_markdown("No background training yet.")
            # viser 1.1.1: a uPlot created with empty data never draws later data; one dummy
            # point and hidden until the first test block works.
            dummy = np.zeros(1)
            self.curve = gui.add_uplot(
                data=(dummy, dummy, dummy), visible=False,
                series=(
                    viser.uplot.Series(label="episodes"),
                    viser.uplot.Series(label="success", stroke="#2f9e44", width=2),
                    viser.uplot.Series(label="collisions", stroke="#e03131", width=2),
                ),
                scales={"x": viser.uplot.Scale(time=False, auto=True),
                        "y": viser.uplot.Scale(range=(0.0, 1.05))},
                title="test blocks (greedy, fixed starts)", aspect=1.6)
            self.transfer = gui.add_markdown("")
        self._world = world

    def _set(self, key: str, handle: viser.GuiMarkdownHandle | viser.GuiHtmlHandle,
             content: str) -> None:
        if self._last.get(key) != content:
            handle.content = content
            self._last[key] = content

    def show(self, frame: Frame) -> None:
        state = frame.state
        if frame.world is not self._world:
            self._world = frame.world
            self.legend.content = legend_html(frame.world.arrays.landmarks, state.sim.num_actions)
        self._set("status", self.status, status_markdown(state))
        landmarks = () if frame.observation is None else tuple(frame.observation.landmarks)
        self._set("bits", self.bits, bits_html(frame.variant, frame.rlpr, landmarks))
        last = frame.last
        action = None if last is None else last.action
        self._set("q", self.q_bars, q_bars_html(frame.q_fine, frame.q_coarse, grlpr=frame.grlpr,
                                                action=action,
                                                explored=bool(last and last.explored)))
        self._set("learning", self.learning, learning_markdown(
            0.0 if last is None else last.td_error, 0 if last is None else last.traces,
            state.learning, state.observations))

    # --- TrainingListener (called from job threads; viser setters are thread-safe) ----
    def training_progress(self, fraction: float, message: str) -> None:
        with self._lock:
            self.progress.visible = fraction < 1.0
            setattr(self.progress, "value", 100.0 * fraction)  # noqa: B010 (typed read-only)
            self.training.content = message

    def training_curve(self, points: list[CurvePoint]) -> None:
        with self._lock:
            self.curve.data = (
                np.array([p.episode for p in points], float),
                np.array([p.success_rate for p in points], float),
                np.array([p.collision_rate for p in points], float),
            )
            self.curve.visible = True
            last = points[-1]
            self.training.content = (
                f"{last.episode} episodes: success **{last.success_rate:.0%}**, "
                f"collisions **{last.collision_rate:.0%}** ({len(points)} test blocks)")
            self.progress.visible = True

    def show_transfer(self, result: TransferResult | str) -> None:
        if isinstance(result, str):
            self.transfer.content = result
            return
        method = {"ad-hoc": "ad-hoc (GRLPR as it is; Conf of its psi_r tile)",
                  "eq2": "Eq. 2", "eq5": "Eq. 5"}[result.method]
        self.transfer.content = (
            f"**Transfer** {method} → **{result.target}**: Conf(π') = "
            f"**{result.conf:.3f}** (Eq. 4) · {result.observations} observations of the "
            f"source · {result.codes_with_data} of {result.num_codes} psi_r codes with data · "
            "driving there in test mode")

    def remove(self) -> None:
        for folder in (self._folder, self._legend_folder, self._curve_folder):
            folder.remove()


class SessionView:
    """A session's scene and info panel; :meth:`publish` is the session's publisher."""

    def __init__(self, scene: viser.SceneApi, gui: viser.GuiApi, world: WorldView,
                 config: SimConfig, atomic: Callable[[], AbstractContextManager[None]],
                 flush: Callable[[], None] = lambda: None, *, variant: str = "eq1",
                 near_depth: float = 0.5,
                 on_world: Callable[[WorldView], None] | None = None) -> None:
        self.options = ViewOptions()
        self.world = WorldScene(scene, world, robot_radius=config.robot_radius)
        self.perception = PerceptionView(scene)
        self.regions = RegionsView(scene, variant, config.robot_radius, near_depth)  # type: ignore[arg-type]
        self.q_map = QMapView(scene)
        self.traces = TraceView(scene)
        self.info = InfoPanel(gui, world, config)
        self.followers: list[Callable[[SessionState], None]] = []  # e.g. a control panel
        self.frame_followers: list[Callable[[Frame], None]] = []  # e.g. the explore highlight
        self._atomic = atomic
        self._flush = flush
        self._on_world = on_world

    def publish(self, frame: Frame) -> None:
        x, y, theta = frame.state.pose
        options = self.options
        with self._atomic():
            if frame.world is not self.world.world:
                self.world.set_world(frame.world)
                if self._on_world is not None:
                    self._on_world(frame.world)
            self.world.show(RobotPose(x, y, theta), frame.trail)
            self.perception.show((x, y, theta), frame.observation)
            self.regions.set_visible(options.regions, options.region_labels)
            self.regions.show(frame.variant, frame.rlpr)
            self.q_map.show(frame.q_map, frame.view.q_map, options.q_map_quantity)
            self.traces.show(frame.heat)
            self.info.show(frame)
            for follow in list(self.followers):
                follow(frame.state)
            for follow_frame in list(self.frame_followers):
                follow_frame(frame)
        # A frame is complete: send it now rather than at the end of viser's ~1/60 s message
        # window (frames are already limited to the session's frame rate).
        self._flush()
