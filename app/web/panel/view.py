"""What one session looks like on one scene and one panel: :class:`SessionView`.

The scene part (world, robot, perception, RLPR regions, teaching views) and the read-only
panel (status, psi, Q bars, learning numbers, legend, learning curve, transfer result) are
updated together from a :class:`~app.web.session.session_state.Frame`, inside one ``atomic()``
batch. Only what changed is sent.
"""

from __future__ import annotations

import html
import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass

import numpy as np
import viser

from app.reference_curves import Setting, reference_for
from app.web.panel.controller import CurvePoint, TrainingListener, TransferResult
from app.web.panel.html import bits_html, learning_html, legend_html, q_bars_html, text_html
from app.web.scene.framecost import FrameCosts
from app.web.scene.overlays import MapQuantity, PerceptionView, QMapView, RegionsView, TraceView
from app.web.scene.world_scene import RobotPose, WorldScene
from app.web.session.livecurve import CurvePlot, reference_setting
from app.web.session.session_state import Frame, SessionState
from app.web.session.world_view import WorldView
from rlpr.readings import DEFAULT_READING, get_reading
from sim.config import SimConfig

TEXT_RATE = 10.0
"""Times a second the panel's text follows a playing session (commands show at once)."""
TEXT_FRAMES = 3
"""... and at most every this many frames: when the server is short of time and the frame
clock lowers every tab's rate, the text thins out before the scene does (at 30 frames/s the
two limits are the same; at 12 the text changes 4 times a second). 40 tabs on one process,
six alternating pairs: 10 % less server time a frame (docs/web.md)."""


def _no_lap(_: str) -> None:
    pass


def status_html(state: SessionState) -> str:
    """The session's status lines. HTML, not markdown: viser's client parses markdown anew
    at every change (3-4 ms a time in software-rendered Chromium, on the page's one busy
    thread), and this text changes up to :data:`TEXT_RATE` times a second."""
    x, y, theta = state.pose
    note = " · <i>placeholder world</i>" if state.world_source == "placeholder" else ""
    sim = state.sim
    noise = "perfect lines ·" if sim.rho is None else f"rho {sim.rho} ·"
    speed = ("as fast as possible" if state.steps_per_second is None
             else f"{state.steps_per_second:g} steps/s")
    e = html.escape
    return text_html(
        f"<b>{e(state.world)}</b> · episode {state.episode} · step "
        f"{state.steps} · <b>{e(state.status)}</b> · return {state.episode_return:+.2f}<br>"
        f"pose ({x:.2f}, {y:.2f}, {theta:+.2f} rad) · "
        f"{'playing' if state.playing else 'paused'} at {speed}{note}<br>"
        f"reading {e(state.reading)} · noise: {noise} prolongation {sim.prolongation:.2f} m · "
        f"sigma {sim.sigma:.2f}<br>"
        f"policy: {e(state.policy)} · goals {state.goals} · collisions {state.collisions} · "
        f"{state.detected_lines} detected pieces"
    )


ANSWER_ATTRIBUTE = "data-rlpr-answer"
"""In the hidden HTML that every frame answering a command carries (the hooks look for it)."""


def answer_html(count: int) -> str:
    return f'<i {ANSWER_ATTRIBUTE}="{count}"></i>'


def rate_markdown(rate: float, reduced: bool) -> str:
    """The panel's note when the server gives every tab fewer frames than it would like."""
    if not reduced:
        return ""
    return (f"**Reduced frame rate**: the server is busy, so every tab gets about "
            f"**{max(1, round(rate))} frames/s**; learning goes on at its own speed.")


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
        self._inputs: dict[str, object] = {}
        self._text_time = 0.0  # when the text was last brought up to date
        self._lock = threading.Lock()
        self.costs = FrameCosts()  # the curve's updates (the view's laps share it)
        self._folder = gui.add_folder("What the robot sees", order=order)
        with self._folder:
            self.status = gui.add_html(text_html("connecting…"))
            self.rate_note = gui.add_markdown("", visible=False)
            self.bits = gui.add_html("")
            self.q_bars = gui.add_html("")
            self.learning = gui.add_html("")
            # Marks the frame that answers a command; never shown (static/viewer-hooks.js,
            # part 4: in software WebGL the page waits for it before drawing again).
            self.answer = gui.add_html("", visible=False)
        self._answers = 0
        self._legend_folder = gui.add_folder("Legend", order=order + 0.1,
                                             expand_by_default=False)
        with self._legend_folder:
            self.legend = gui.add_html(legend_html(world.arrays.landmarks, config.num_actions))
        self._curve_folder = gui.add_folder("Learning curve", order=order + 0.2)
        with self._curve_folder:
            self.progress = gui.add_progress_bar(0.0, visible=False)
            self.training = gui.add_markdown("No background training yet.")
            # the test blocks with the reference behind them (app.web.session.livecurve),
            # hidden until the first test block
            self.curve_plot = CurvePlot(gui, title="test blocks (greedy, fixed starts)",
                                        labels=("success", "collisions"), visible=False)
            self.curve = self.curve_plot.handle
            self.reference = self.curve_plot.switch  # the live curve may follow it too
            self.transfer = gui.add_markdown("")
        self._world = world
        self._points: list[CurvePoint] = []  # the background training's, for redrawing
        self._setting: Setting | None = None  # the session's, for the curve's reference

    def _set(self, key: str, handle: viser.GuiMarkdownHandle | viser.GuiHtmlHandle,
             content: str) -> None:
        if self._last.get(key) != content:
            handle.content = content
            self._last[key] = content

    def _changed(self, key: str, inputs: object) -> bool:
        """Whether ``inputs`` of a panel part differ from the last frame's (else its HTML
        is not even built)."""
        if self._inputs.get(key) == inputs:
            return False
        self._inputs[key] = inputs
        return True

    def show(self, frame: Frame, costs: FrameCosts | None = None) -> None:
        """The panel's text for ``frame``: at once after a command (what a person did shows
        in the same frame), else at most :data:`TEXT_RATE` times a second and every
        :data:`TEXT_FRAMES` frames (the text of a playing session changes every frame, faster
        than anyone reads)."""
        lap = costs.lap if costs is not None else _no_lap
        state = frame.state
        self._follow_setting(state)
        if frame.world is not self._world:
            self._world = frame.world
            self.legend.content = legend_html(frame.world.arrays.landmarks, state.sim.num_actions)
        self._show_rate(frame)
        if frame.commanded:
            self._answers += 1
            self.answer.content = answer_html(self._answers)
        now = time.monotonic()
        interval = max(1.0 / TEXT_RATE, TEXT_FRAMES / max(frame.rate, 1.0))
        if not frame.commanded and now - self._text_time < interval:
            return
        self._text_time = now
        self._set("status", self.status, status_html(state))
        lap("status")
        landmarks = () if frame.observation is None else tuple(frame.observation.landmarks)
        if self._changed("bits", (frame.variant, frame.rlpr, landmarks)):
            self._set("bits", self.bits, bits_html(frame.variant, frame.rlpr, landmarks))
        lap("chips")
        last = frame.last
        action = None if last is None else last.action
        explored = bool(last and last.explored)
        # the bars print three decimals: values equal to those draw the same
        shown = (np.round(frame.q_fine, 3).tobytes(), np.round(frame.q_coarse, 3).tobytes(),
                 frame.grlpr, action, explored)
        if self._changed("q", shown):
            self._set("q", self.q_bars, q_bars_html(frame.q_fine, frame.q_coarse,
                                                    grlpr=frame.grlpr, action=action,
                                                    explored=explored))
        lap("q_bars")
        self._set("learning", self.learning, learning_html(
            0.0 if last is None else last.td_error, 0 if last is None else last.traces,
            state.learning, state.observations))
        lap("learning")

    def _show_rate(self, frame: Frame) -> None:
        note = rate_markdown(frame.rate, frame.reduced)
        if self._last.get("rate") != note:
            self.rate_note.content = note or " "
            self.rate_note.visible = bool(note)
            self._last["rate"] = note

    # --- TrainingListener (called from job threads; viser setters are thread-safe) ----
    def training_progress(self, fraction: float, message: str) -> None:
        with self._lock:
            self.progress.visible = fraction < 1.0
            setattr(self.progress, "value", 100.0 * fraction)  # noqa: B010 (typed read-only)
            self.training.content = message

    def training_curve(self, points: list[CurvePoint]) -> None:
        start = time.thread_time_ns()
        with self._lock:
            self._points = points
            self._draw_curve()
            self.curve_plot.set_visible(True)
            last = points[-1]
            self.training.content = (
                f"{last.episode} episodes: success **{last.success_rate:.0%}**, "
                f"collisions **{last.collision_rate:.0%}** ({len(points)} test blocks)")
            self.progress.visible = True
        self.costs.add("curve", time.thread_time_ns() - start)

    def _follow_setting(self, state: SessionState) -> None:
        """A new reading or noise of the session redraws the curve's reference."""
        setting = reference_setting(state)
        if setting == self._setting:
            return
        with self._lock:
            self._setting = setting
            if self._points:
                self._draw_curve()

    def _draw_curve(self) -> None:
        """The background training's test blocks and, behind them, the reference of the
        session's current setting (under ``self._lock``)."""
        points = self._points
        reference = None if self._setting is None else reference_for(self._setting)
        self.curve_plot.draw(
            np.array([p.episode for p in points], float),
            np.array([p.success_rate for p in points], float),
            np.array([p.collision_rate for p in points], float), reference,
            "Green: this training's greedy test blocks (fixed starts), like the band.")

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
                 near_depth: float = get_reading(DEFAULT_READING).near_depth,
                 on_world: Callable[[WorldView], None] | None = None) -> None:
        self.options = ViewOptions()
        self.world = WorldScene(scene, world, robot_radius=config.robot_radius)
        self.perception = PerceptionView(scene)
        self.regions = RegionsView(scene, variant, config.robot_radius, near_depth)  # type: ignore[arg-type]
        self.q_map = QMapView(scene)
        self.traces = TraceView(scene)
        self.info = InfoPanel(gui, world, config)
        self.costs = self.info.costs  # what each view costs per frame (app.web.scene.framecost)
        self.followers: list[Callable[[SessionState], None]] = []  # e.g. a control panel
        self.frame_followers: list[Callable[[Frame], None]] = []  # e.g. the explore highlight
        self._atomic = atomic
        self._flush = flush
        self._on_world = on_world

    def publish(self, frame: Frame) -> None:
        x, y, theta = frame.state.pose
        options, costs = self.options, self.costs
        costs.add("frame", frame.build_ns)
        costs.start()
        with self._atomic():
            if frame.world is not self.world.world:
                self.world.set_world(frame.world)
                if self._on_world is not None:
                    self._on_world(frame.world)
            self.world.show_robot(RobotPose(x, y, theta))
            costs.lap("robot")
            self.world.show_trail(frame.trail, frame.trail_start, frame.state.episode)
            costs.lap("trail")
            self.perception.show((x, y, theta), frame.observation, costs.lap)
            self.regions.set_near_depth(frame.state.near_depth)
            self.regions.set_visible(options.regions, options.region_labels)
            self.regions.show(frame.variant, frame.rlpr)
            costs.lap("regions")
            self.q_map.show(frame.q_map, frame.view.q_map, options.q_map_quantity)
            costs.lap("q_map")
            self.traces.show(frame.heat)
            costs.lap("traces")
            self.info.show(frame, costs)
            for follow in list(self.followers):
                follow(frame.state)
            costs.lap("controls")
            for follow_frame in list(self.frame_followers):
                follow_frame(frame)
            costs.lap("explore")
        # A frame is complete: send it now rather than at the end of viser's ~1/60 s message
        # window. (Flushing only after commands was tried: a flat-out session then kept
        # viser's event loop from sending in time, and frames merged, 17-20 a second instead
        # of 27-29 in `rlpr-lab bench --only frames`.)
        self._flush()
        costs.end()
