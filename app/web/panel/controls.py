"""The controls of a session: play, pause, step, reset, speed, learn/test mode; the reading
and the noise sliders (rho with a perfect-lines switch, prolongation, sigma); the learner
(epsilon, alpha, gamma, lambda, GRLPR, RLPR variant) and the world. Every change takes effect
on the next step.

viser fires ``on_update`` also when the server sets a value (``client_id`` None): the
handlers ignore those, so syncing a widget to the session never sends a command back.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import viser

from app.web.panel.html import text_html
from app.web.panel.view import status_html
from app.web.session.inbox import (
    Command,
    Pause,
    Play,
    Reset,
    SetConfig,
    SetLearnConfig,
    SetLearning,
    SetReading,
    SetSpeed,
    SetTauPrime,
    SetVariant,
    SetWorld,
    Step,
)
from app.web.session.session_state import SessionState
from app.web.session.world_view import WorldView, list_world_names, load_world_view
from rlpr.readings import READINGS, Reading, get_reading
from rlpr.regions import VARIANTS
from sim.config import SimConfig

TAU_BY_WALL = "tau' by wall (what-if, not the paper's)"
MAX_SLIDER_SPEED = 200
"""The speed slider's range is 1 .. this many steps/s (its number box shows steps/s);
"As fast as possible" goes beyond."""
DEFAULT_SPEED = 10
_SPEED_MARKS = ((1, "1"), (50, "50"), (100, "100"), (150, "150"), (200, "200"))
DEFAULT_RHO = 5

Send = Callable[[Command], Any]


class WorldCatalog(Protocol):
    """Where the world dropdown's names come from (the shipped and the user's worlds)."""

    def world_names(self) -> list[str]: ...
    def open_world(self, name: str) -> WorldView: ...

__all__ = ["MAX_SLIDER_SPEED", "ControlPanel", "speed_label", "status_html"]


def reading_markdown(reading: Reading, note: str = "") -> str:
    """The reading's main numbers under its dropdown, and why it last changed."""
    text = (f"forward step {reading.forward_step:g} m · turn {reading.turn_angle_deg:g}° · "
            f"near regions {reading.near_depth:g} m deep · ranges {reading.line_range:g} / "
            f"{reading.landmark_range:g} m · step limit {reading.step_limit} "
            "(`rlpr-lab readings` lists all)")
    if note:
        text = f"**{note[:1].upper()}{note[1:]}.**  \n{text}"
    return text


def speed_label(steps_per_second: float | None) -> str:
    return "as fast as possible" if steps_per_second is None else f"{steps_per_second:g} steps/s"


def world_options(names: list[str], selected: str,
                  current: tuple[str, ...]) -> tuple[str, ...]:
    """A world dropdown's options: ``names`` (the worlds there are now), and the selected one
    even if it was deleted meanwhile (its session has it loaded); ``current`` when the same."""
    options = tuple(sorted({*names, selected}))
    return current if options == tuple(current) else options


def set_value(handle: Any, value: Any) -> None:
    """Set a widget's value from the server if it differs (its on_update then fires with
    client_id None, which :func:`by_person` ignores). ``setattr``: viser's stubs type
    ``value`` read-only on some handles although it has a setter."""
    if handle.value != value:
        setattr(handle, "value", value)  # noqa: B010


def by_person(handler: Callable[[], None]) -> Callable[[viser.GuiEvent], None]:
    """An ``on_update`` callback that runs ``handler`` only for a person's change, not for
    a value the server set (the feedback-loop guard)."""

    def callback(event: viser.GuiEvent) -> None:
        if event.client_id is not None:
            handler()

    return callback


class ControlPanel:
    """Buttons, sliders and dropdowns that send commands to one session."""

    def __init__(self, gui: viser.GuiApi, send: Send, state: SessionState,
                 *, with_status: bool = True, worlds: WorldCatalog | None = None) -> None:
        self._send = send
        self._worlds = worlds
        self._sim, self._learn = state.sim, state.learn
        self._seen: dict[str, Any] = {}
        self.message: viser.GuiMarkdownHandle | None = None
        self._folders = [self._simulation(gui, state, with_status), self._noise(gui, state),
                         self._learner(gui, state)]
        self.show(state)

    # --- building ------------------------------------------------------------------------
    def _simulation(self, gui: viser.GuiApi, state: SessionState,
                    with_status: bool) -> viser.GuiFolderHandle:
        folder = gui.add_folder("Simulation", order=0)
        with folder:
            self.status = gui.add_html(text_html("connecting…")) if with_status else None
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, color="green")
            self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT)
            self.reset = gui.add_button("Reset episode", icon=viser.Icon.REFRESH)
            self.speed = gui.add_slider(
                "Speed (steps/s)", min=1, max=MAX_SLIDER_SPEED, step=1,
                initial_value=DEFAULT_SPEED, marks=_SPEED_MARKS,
                hint="Steps per second while playing; the scene still redraws at most 30 "
                "times a second",
            )
            self.fastest = gui.add_checkbox(
                "As fast as possible", False,
                hint="Learn flat out (thousands of steps/s); moving the speed slider turns "
                "it off")
            self.learning = gui.add_checkbox(
                "Learn mode", state.learning,
                hint="On: epsilon-greedy with Q(lambda) updates. Off: greedy test mode, "
                "no learning")
        self.play.on_click(lambda _: self._send(Play()))
        self.pause.on_click(lambda _: self._send(Pause()))
        self.step.on_click(lambda _: self._send(Step()))
        self.reset.on_click(lambda _: self._send(Reset()))
        self.speed.on_update(by_person(self._on_speed_slider))
        self.fastest.on_update(by_person(self._on_speed))
        self.learning.on_update(by_person(lambda: self._send(SetLearning(self.learning.value))))
        return folder

    def _noise(self, gui: viser.GuiApi, state: SessionState) -> viser.GuiFolderHandle:
        sim = state.sim
        folder = gui.add_folder("Reading and noise", order=1)
        with folder:
            names = list(READINGS)
            if state.reading not in names:
                names.append(state.reading)
            self.reading = gui.add_dropdown(
                "Reading", names, initial_value=state.reading,
                hint="A named reading of the numbers the paper leaves open (step sizes, action "
                "noise, sensor ranges, near-region depth, ...). Another reading is a new, "
                "empty learner; world and noise stay")
            self.reading_note = gui.add_markdown(
                reading_markdown(get_reading(state.reading), state.reading_note))
            self.perfect = gui.add_checkbox(
                "Perfect lines", sim.rho is None,
                hint="Perfect line detection (rho = none); moving the rho slider turns it off")
            self.rho = gui.add_slider(
                "rho (holes)", min=0, max=40, step=1,
                initial_value=DEFAULT_RHO if sim.rho is None else sim.rho,
                hint="Line noise: k in 0..rho+1 holes of 0.2 m per 5 m of wall")
            self.prolongation = gui.add_slider(
                "Prolongation (m)", min=0.0, max=0.2, step=0.01, initial_value=sim.prolongation,
                hint="Each detected piece is lengthened by this at both ends")
            self.sigma = gui.add_slider(
                "sigma", min=0.0, max=1.0, step=0.05, initial_value=sim.sigma,
                hint="Landmark reliability: a scan is correct with probability sigma")
            self.tau_by_wall = gui.add_checkbox(
                TAU_BY_WALL, state.tau_prime == "wall",
                hint="What-if, NOT the paper's Eq. (1): tau' set when the pieces of one wall "
                "meet both regions, so a hole over the border no longer turns it off "
                "(rlpr-lab reproduce eq5-cause). Off: the paper's, one piece across the border")
        self.tau_by_wall.on_update(by_person(
            lambda: self._send(SetTauPrime("wall" if self.tau_by_wall.value else "piece"))))
        self.reading.on_update(by_person(self._on_reading))
        self.perfect.on_update(by_person(self._on_noise))
        self.rho.on_update(by_person(self._on_rho))
        self.prolongation.on_update(by_person(self._on_noise))
        self.sigma.on_update(by_person(self._on_noise))
        return folder

    def _learner(self, gui: viser.GuiApi, state: SessionState) -> viser.GuiFolderHandle:
        learn = state.learn
        folder = gui.add_folder("Learner and world", order=2)
        with folder:
            self.epsilon = gui.add_slider("epsilon", min=0.0, max=1.0, step=0.01,
                                          initial_value=learn.epsilon)
            self.alpha = gui.add_slider("alpha", min=0.01, max=1.0, step=0.01,
                                        initial_value=learn.alpha)
            self.gamma = gui.add_slider("gamma", min=0.0, max=1.0, step=0.01,
                                        initial_value=learn.gamma)
            self.lam = gui.add_slider("lambda", min=0.0, max=1.0, step=0.01,
                                      initial_value=learn.lam)
            self.grlpr = gui.add_checkbox(
                "GRLPR", learn.grlpr, hint="Generalise over the landmarks: Q = fine (c, psi_r) "
                "+ coarse psi_r tile")
            self.variant = gui.add_dropdown(
                "RLPR variant", VARIANTS, initial_value=state.variant,
                hint="eq1: Eq. (1), 11 bits; split: Fig. 2c, 13 bits. A new variant is a new, "
                "empty learner")
            names = self._worlds.world_names() if self._worlds else list_world_names()
            if state.world not in names:
                names.append(state.world)
            self.world = gui.add_dropdown(
                "World", names, initial_value=state.world,
                hint="A new simulator; the learner's table is kept (it fits any world)")
            self.message = gui.add_markdown("")
        for slider in (self.epsilon, self.alpha, self.gamma, self.lam, self.grlpr):
            slider.on_update(by_person(self._on_learn))
        self.variant.on_update(by_person(
            lambda: self._send(SetVariant("split" if self.variant.value == "split" else "eq1"))))
        self.world.on_update(by_person(self._on_world))
        return folder

    # --- handlers --------------------------------------------------------------------------
    def _on_speed_slider(self) -> None:
        set_value(self.fastest, False)  # fires on_update with client_id None: ignored
        self._on_speed()

    def _on_speed(self) -> None:
        speed = min(max(float(self.speed.value), 1.0), float(MAX_SLIDER_SPEED))
        self._send(SetSpeed(None if self.fastest.value else speed))

    def _on_reading(self) -> None:
        name = str(self.reading.value)
        if name in READINGS:
            self._send(SetReading(name))

    def _on_rho(self) -> None:
        if self.perfect.value:
            set_value(self.perfect, False)  # fires on_update with client_id None: ignored
        self._on_noise()

    def _on_noise(self) -> None:
        rho = None if self.perfect.value else int(self.rho.value)
        self._sim = self._sim.model_copy(update={
            "rho": rho, "prolongation": float(self.prolongation.value),
            "sigma": float(self.sigma.value)})
        self._send(SetConfig(self._sim))

    def _on_learn(self) -> None:
        self._learn = self._learn.model_copy(update={
            "epsilon": float(self.epsilon.value), "alpha": float(self.alpha.value),
            "gamma": float(self.gamma.value), "lam": float(self.lam.value),
            "grlpr": bool(self.grlpr.value)})
        self._send(SetLearnConfig(self._learn))

    def _on_world(self) -> None:
        try:
            name = str(self.world.value)
            world = self._worlds.open_world(name) if self._worlds else load_world_view(name)
        except ValueError as error:
            if self.message is not None:
                self.message.content = f"**World not loaded:** {error}"
            return
        self._send(SetWorld(world))

    # --- following the session -------------------------------------------------------------
    def _follow(self, key: str, value: Any, apply: Callable[[Any], None]) -> None:
        """Set a widget when the session's value changed (not when a person is moving it)."""
        if key in self._seen and self._seen[key] == value:
            return
        self._seen[key] = value
        apply(value)

    def show(self, state: SessionState) -> None:
        if self.status is not None:
            self.status.content = status_html(state)

        self._follow("reading", (state.reading, state.reading_note),
                     lambda _: self._show_reading(state))
        self._follow("learning", state.learning, lambda v: set_value(self.learning, v))
        self._follow("variant", state.variant, lambda v: set_value(self.variant, v))
        self._follow("world", state.world, self._show_world)
        self._follow("grlpr", state.learn.grlpr, self._show_grlpr)
        self._follow("tau_prime", state.tau_prime,
                     lambda v: set_value(self.tau_by_wall, v == "wall"))

    def offer_worlds(self, names: list[str]) -> None:
        """The worlds there are now, saved or deleted since (keeps the selection)."""
        self.world.options = world_options(names, self.world.value, self.world.options)

    def _show_reading(self, state: SessionState) -> None:
        """Another reading (the dropdown, a loaded policy's): the widgets follow, and the
        fields no widget holds come from the session's configs from now on."""
        self._sim, self._learn = state.sim, state.learn
        if state.reading not in self.reading.options:
            self.reading.options = (*self.reading.options, state.reading)
        set_value(self.reading, state.reading)
        self.reading_note.content = reading_markdown(get_reading(state.reading),
                                                     state.reading_note)

    def _show_world(self, name: str) -> None:
        if name not in self.world.options:
            self.world.options = (*self.world.options, name)
        set_value(self.world, name)

    # --- a demo or lesson set these (app.web.teaching.stage); the widgets follow ----------------
    def reflect_speed(self, speed: float | None) -> None:
        set_value(self.fastest, speed is None)
        if speed is not None:
            set_value(self.speed, min(max(round(speed), 1), MAX_SLIDER_SPEED))

    def reflect_noise(self, sim: SimConfig) -> None:
        self._sim = sim
        set_value(self.perfect, sim.rho is None)
        if sim.rho is not None:
            set_value(self.rho, sim.rho)
        set_value(self.prolongation, sim.prolongation)
        set_value(self.sigma, sim.sigma)

    def _show_grlpr(self, grlpr: bool) -> None:
        """Loading or transferring a policy switches GRLPR; the sliders only ever change here
        (their handlers read every widget, so they need no following)."""
        self._learn = self._learn.model_copy(update={"grlpr": grlpr})
        set_value(self.grlpr, grlpr)

    def remove(self) -> None:
        for folder in self._folders:
            folder.remove()
