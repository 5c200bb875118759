"""The control panel of a session: play, pause, step, reset, speed, and a status line."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import viser

from app.web.session import Command, Pause, Play, Reset, SessionState, SetSpeed, Step

SPEEDS: tuple[float | None, ...] = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, None)
"""Steps per second the speed slider offers, by slider position; None = as fast as possible."""
DEFAULT_SPEED_INDEX = SPEEDS.index(10)
_SPEED_MARKS = ((0, "1"), (3, "10"), (6, "100"), (10, "max"))

Send = Callable[[Command], Any]


def speed_label(steps_per_second: float | None) -> str:
    return "as fast as possible" if steps_per_second is None else f"{steps_per_second:g} steps/s"


def status_markdown(state: SessionState) -> str:
    x, y, theta = state.pose
    note = " · *placeholder world*" if state.world_source == "placeholder" else ""
    return (
        f"**{state.world}** · episode {state.episode} · step {state.steps} · "
        f"**{state.status}** · return {state.episode_return:+.2f}  \n"
        f"pose ({x:.2f}, {y:.2f}, {theta:+.2f} rad) · "
        f"{'playing' if state.playing else 'paused'} at {speed_label(state.steps_per_second)}"
        f"{note}"
    )


class ControlPanel:
    """Buttons and sliders that send commands to one session."""

    def __init__(self, gui: viser.GuiApi, send: Send, *, with_status: bool = True) -> None:
        self._send = send
        self._folder = gui.add_folder("Simulation", order=0)
        with self._folder:
            self.status = gui.add_markdown("connecting…") if with_status else None
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, color="green")
            self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT)
            self.reset = gui.add_button("Reset episode", icon=viser.Icon.REFRESH)
            self.speed = gui.add_slider(
                "Speed (steps/s)", min=0, max=len(SPEEDS) - 1, step=1,
                initial_value=DEFAULT_SPEED_INDEX, marks=_SPEED_MARKS,
                hint="Positions 0..10 = 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000 steps/s, "
                "as fast as possible; the scene still redraws at most 30 times a second",
            )
        self.play.on_click(lambda _: self._send(Play()))
        self.pause.on_click(lambda _: self._send(Pause()))
        self.step.on_click(lambda _: self._send(Step()))
        self.reset.on_click(lambda _: self._send(Reset()))
        self.speed.on_update(self._on_speed)

    def _on_speed(self, event: viser.GuiEvent) -> None:
        if event.client_id is None:
            return  # set by the server, not by a person: nothing to send
        index = min(max(int(self.speed.value), 0), len(SPEEDS) - 1)
        self._send(SetSpeed(SPEEDS[index]))

    def show(self, state: SessionState) -> None:
        if self.status is not None:
            self.status.content = status_markdown(state)

    def remove(self) -> None:
        self._folder.remove()
