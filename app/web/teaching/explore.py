"""Explore by hand: place, turn and drive the robot, freeze the noise, ask what a bit or a
region means (docs/web.md, "Explore by hand").

* Drag the robot to move it, drag the red knob ahead of it to turn it; click (tap) the floor
  to put it there. Every new pose is a :class:`~app.web.session.inbox.Place` (an observation, no
  step, no learning); while dragging, a new one is sent only when the last one has been
  applied, so the scene follows as fast as the session draws (its frame rate) and no queue
  builds up.
* Drive: the three actions as buttons (the landing page maps W/A/D and the arrow keys to
  them, ``static/teach.js``), each one noisy step as the simulator takes it; Q/E turn on the
  spot. Learning is off for these steps unless "Learn from my steps" is ticked.
* "Explain bit" (or hovering a bit chip on the landing page) outlines the region(s) of a bit
  and draws the detected pieces that set it; clicking a region in the scene names it and its
  bits.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

import viser

from app.web.panel.controls import by_person, set_value
from app.web.panel.view import SessionView
from app.web.scene.explain import describe_bit, describe_region, pieces_setting_bit, region_at
from app.web.scene.highlight import BitHighlight
from app.web.session.inbox import Command, Drive, FreezeNoise, Pause, Place, Play, Turn
from app.web.session.session_state import Frame, SessionState
from rlpr.regions import Variant, num_bits, regions
from sim.config import FORWARD, TURN_LEFT, TURN_RIGHT
from sim.placement import free_space, placeable

Send = Callable[[Command], Any]
DRIVE = {"forward": FORWARD, "left": TURN_LEFT, "right": TURN_RIGHT}
TURN_STEP = math.radians(15)
TURNS = {"⟲ 15°": TURN_STEP, "⟳ 15°": -TURN_STEP}
OFF = "off"
_KNOB_AHEAD, _KNOB_Z, _KNOB_RADIUS = 0.55, 0.07, 0.1
_KNOB_COLOUR = (220, 40, 40)


class ExplorePanel:
    """The "Explore by hand" folder of one panel and the scene gestures it answers."""

    def __init__(self, gui: viser.GuiApi, scene: viser.SceneApi, send: Send,
                 view: SessionView, state: SessionState, *,
                 steers: Callable[[int], bool], order: float = 0.55) -> None:
        """``steers(client_id)``: whether that client's gestures count (the tab itself, or
        the presenter in shared mode). The folder comes right after "What the robot sees"
        (order 0.5): its readout changes height, which must not move the bit chips above."""
        self._send = send
        self._view = view
        self._scene = scene
        self._steers = steers
        self._lock = threading.Lock()
        self._drawing = threading.Lock()  # one refresh at a time (session and GUI threads)
        self._state = state
        self._frame: Frame | None = None
        self._pending: tuple[float, float, float] | None = None
        self._in_flight: Future[SessionState] | None = None
        self._resume = False
        self._grab = (0.0, 0.0)  # where on the body the drag took hold, relative to its centre
        self._selection: tuple[str, int | str] | None = None
        self._shown = ""
        self._build(gui, state.variant, order)  # type: ignore[arg-type]
        self.highlight = BitHighlight(scene)
        self._knob = scene.add_cylinder(  # a flat red disc ahead of the robot: drag to turn
            "/live/robot/explore/knob", radius=_KNOB_RADIUS, height=0.02, color=_KNOB_COLOUR,
            position=(0.0, _KNOB_AHEAD, _KNOB_Z), cast_shadow=False, receive_shadow=False)
        self._body = view.world.body
        self._body.on_drag(self._on_body_drag)
        self._knob.on_drag(self._on_knob_drag)
        scene.on_click()(self._on_scene_click)
        view.frame_followers.append(self.show)

    # --- the folder ---------------------------------------------------------------------
    def _build(self, gui: viser.GuiApi, variant: Variant, order: float) -> None:
        self.folder = gui.add_folder("Explore by hand", order=order)
        with self.folder:
            gui.add_markdown(
                "Drag the robot to move it, drag the red knob to turn it, click the floor to "
                "put it there (no step, nothing learned). Keys on the landing page: W/A/D or "
                "the arrows drive, Q/E turn.")
            self.drive = gui.add_button_group("Drive", tuple(DRIVE))
            self.turn = gui.add_button_group("Turn on the spot", tuple(TURNS))
            self.click_places = gui.add_checkbox(
                "Click places the robot", True,
                hint="A click (tap) on the floor puts the robot there, heading kept")
            self.freeze = gui.add_checkbox(
                "Freeze noise", False,
                hint="Keep the holes, jitter and lost scans of this scan while you move the "
                "robot by hand; every step the robot takes draws new noise, which is kept then")
            self.learn_steps = gui.add_checkbox(
                "Learn from my steps", False,
                hint="Off: your steps change no Q-value. On: Q(lambda) learns from them")
            self.explain = gui.add_button_group("Explain bit", self._bit_options(variant))
            self.readout = gui.add_markdown("Pick a bit, or click a region in the scene.")
        self.drive.on_click(lambda event: self._on_drive(str(event.target.value), event))
        self.turn.on_click(lambda event: self._on_turn(str(event.target.value), event))
        self.freeze.on_update(by_person(lambda: self._send(FreezeNoise(bool(self.freeze.value)))))
        self.explain.on_click(lambda event: self._on_explain(str(event.target.value)))
        self._variant: Variant = variant

    @staticmethod
    def _bit_options(variant: Variant) -> tuple[str, ...]:
        return (OFF, *(str(k) for k in range(num_bits(variant))))

    def _allowed(self, event: Any) -> bool:
        client_id = getattr(event, "client_id", None)
        return client_id is not None and self._steers(client_id)

    def _on_drive(self, name: str, event: Any) -> None:
        if name not in DRIVE or not self._allowed(event):
            return
        if self._state.playing:
            self._send(Pause())
        self._send(Drive(DRIVE[name], learn=bool(self.learn_steps.value)))

    def _on_turn(self, name: str, event: Any) -> None:
        if name in TURNS and self._allowed(event):
            self._send(Turn(TURNS[name]))

    def _on_explain(self, value: str) -> None:
        with self._lock:
            self._selection = None if value == OFF or not value.isdigit() else ("bit", int(value))
        self._refresh()

    def reflect_explore(self, explain_bit: int | str | None, freeze: bool | None,
                        hand_learning: bool | None = None) -> None:
        """A demo or lesson chose these (app.web.teaching.stage); None leaves them."""
        if freeze is not None:
            set_value(self.freeze, freeze)
        if hand_learning is not None:
            set_value(self.learn_steps, hand_learning)
        if explain_bit is not None:
            value = str(explain_bit)
            if value not in self.explain.options:
                value = OFF
            set_value(self.explain, value)
            self._on_explain(value)

    @property
    def selection(self) -> tuple[str, int | str] | None:
        """What "Explain" shows: ("bit", k), ("region", name) or None."""
        with self._lock:
            return self._selection

    # --- gestures in the scene ----------------------------------------------------------
    async def _on_body_drag(self, event: viser.SceneNodeDragEvent[Any]) -> None:
        if not self._allowed(event):
            return
        x, y, theta = self._state.pose
        if event.phase == "start":
            self._resume = self._state.playing
            if self._resume:
                self._send(Pause())
            self._grab = (event.start_position[0] - x, event.start_position[1] - y)
            return
        gx, gy = self._grab
        self._place((event.end_position[0] - gx, event.end_position[1] - gy, theta))
        if event.phase == "end" and self._resume:
            self._resume = False
            self._send(Play())

    async def _on_knob_drag(self, event: viser.SceneNodeDragEvent[Any]) -> None:
        if not self._allowed(event) or event.phase == "start":
            return
        x, y, _ = self._state.pose
        dx, dy = event.end_position[0] - x, event.end_position[1] - y
        if math.hypot(dx, dy) > 1e-3:
            self._place((x, y, math.atan2(dy, dx)))

    def _on_scene_click(self, event: viser.SceneClickEvent) -> None:
        if not self._allowed(event):
            return
        point = floor_point(event.ray_origin, event.ray_direction)
        if point is None:
            return
        x, y, theta = self._state.pose
        local = robot_frame(point, (x, y, theta))
        name = region_at(self._variant, self._view.regions.config, *local)
        box = self._view.regions.config.box_half_size
        if name is not None:
            with self._lock:
                self._selection = ("region", name)
            self._refresh()
        elif max(abs(local[0]), abs(local[1])) > box and self.click_places.value:
            self._place((point[0], point[1], theta))

    def _place(self, pose: tuple[float, float, float]) -> None:
        """Send ``pose`` (if the robot fits there); while an earlier one is not applied yet,
        keep only the newest."""
        world, radius = self._view.world.world, self._state.sim.robot_radius
        if not (placeable(world.arrays, radius, pose[0], pose[1])
                and free_space(world.world, radius).contains(pose[0], pose[1])):
            return  # the robot stops at the wall the pointer crosses
        with self._lock:
            self._pending = pose
            busy = self._in_flight is not None and not self._in_flight.done()
        if not busy:
            self._send_pending()

    def _send_pending(self) -> None:
        with self._lock:
            pose, self._pending = self._pending, None
            if pose is None:
                return
            future: Future[SessionState] = self._send(Place(pose))
            self._in_flight = future
        future.add_done_callback(lambda _: self._send_pending())

    # --- following the session (called in the session thread, inside its frame) --------
    def show(self, frame: Frame) -> None:
        self._frame, self._state = frame, frame.state
        if frame.variant != self._variant:
            self._variant = frame.variant
            self.explain.options = self._bit_options(frame.variant)
            names = {r.name for r in regions(frame.variant)}
            with self._lock:  # keep what exists in the new variant too
                kind, what = self._selection or ("", "")
                if (kind == "bit" and int(what) >= num_bits(frame.variant)) or \
                        (kind == "region" and what not in names):
                    self._selection = None
        self._refresh()

    def _refresh(self) -> None:
        with self._drawing:
            self._redraw()

    def _redraw(self) -> None:
        frame = self._frame
        with self._lock:
            selection = self._selection
        if frame is None or frame.observation is None:
            return
        obs, variant, rlpr = frame.observation, frame.variant, frame.rlpr
        config = self._view.regions.config
        if selection is None:
            self.highlight.clear()
            text = "Pick a bit, or click a region in the scene."
        elif selection[0] == "bit":
            bit = int(selection[1])
            setting = pieces_setting_bit(obs.lines_robot, variant, bit, config.box_half_size,
                                         config.near_depth)
            self.highlight.show_bit(variant, bit, config, obs.lines_world[setting])
            text = describe_bit(variant, bit, rlpr, int(setting.sum()), len(setting))
        else:
            name = str(selection[1])
            self.highlight.show_regions(variant, (name,), config)
            self.highlight.hide_pieces()
            text = describe_region(variant, name, rlpr)
        if text != self._shown:
            self.readout.content = text
            self._shown = text

    def remove(self) -> None:
        if self.show in self._view.frame_followers:
            self._view.frame_followers.remove(self.show)
        self._body.remove_drag_callback(self._on_body_drag)
        self._scene.remove_click_callback(self._on_scene_click)
        self._knob.remove()
        self.highlight.remove()
        self.folder.remove()


def floor_point(origin: tuple[float, float, float],
                direction: tuple[float, float, float]) -> tuple[float, float] | None:
    """Where a ray from the camera meets the floor z = 0 (None if it does not)."""
    if direction[2] >= -1e-9:
        return None
    t = -origin[2] / direction[2]
    return origin[0] + t * direction[0], origin[1] + t * direction[1]


def robot_frame(point: tuple[float, float], pose: tuple[float, float, float]
                ) -> tuple[float, float]:
    """World point -> robot frame (+y along the heading, +x to the right)."""
    x, y, theta = pose
    dx, dy = point[0] - x, point[1] - y
    s, c = math.sin(theta), math.cos(theta)
    return dx * s - dy * c, dx * c + dy * s
