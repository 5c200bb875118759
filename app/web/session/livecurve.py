"""The live learner's own curve: the share of its episodes that reach the goal or collide,
per block of :data:`BLOCK` finished episodes, as the session plays (learn mode: with
exploration, epsilon-greedy; not the greedy test blocks of a background training).

Read from the session's state in its frames (episodes started, goals, collisions of the
current learner); a new learner (adopted, loaded, a new variant) starts a new curve.

Both learning curves of the panel (this one and the background training's,
:class:`~app.web.panel.view.InfoPanel`) are a :class:`CurvePlot`: the curve with the
reference behind it (:mod:`app.reference_curves`: the paper's level and our five seeds for
the session's reading and noise), a word under it on which is which, and a
:class:`ReferenceSwitch` that shows or hides the reference.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import viser

from app.reference_curves import Reference, Setting, reference_for
from app.web.session.session_state import Frame, SessionState

BLOCK = 100
REFERENCE_LABEL = "Reference: paper + 5 seeds"
GOAL, COLLISION = "#2f9e44", "#e03131"
BAND_EDGE, BAND_FILL, BAND_MEAN = "rgba(25,113,194,0.45)", "rgba(25,113,194,0.14)", "#1971c2"
PAPER = "#495057"
_NO_POINTS = viser.uplot.Series_Points(show=False)
_REFERENCE_SERIES = (
    viser.uplot.Series(label="5 seeds min", stroke=BAND_EDGE, width=1, points=_NO_POINTS),
    viser.uplot.Series(label="mean", stroke=BAND_MEAN, width=1.5, dash=(6, 4),
                       points=_NO_POINTS),
    viser.uplot.Series(label="max", stroke=BAND_EDGE, width=1, points=_NO_POINTS),
    viser.uplot.Series(label="paper", stroke=PAPER, width=1.5, dash=(2, 3), points=_NO_POINTS),
)
"""Drawn first, so behind the curve (uPlot draws its series in order); the band fills
between min (1) and max (3)."""


def reference_setting(state: SessionState) -> Setting:
    """What of the session's state picks its reference."""
    sim = state.sim
    return Setting(state.reading, state.world, sim.rho, sim.prolongation, sim.sigma,
                   state.variant, state.learn.grlpr, sim.escape_actions)


class ReferenceSwitch:
    """The checkbox that shows or hides the reference in the plots that follow it (always
    visible: it may stand for plots that are not shown yet)."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self.checkbox = gui.add_checkbox(
            REFERENCE_LABEL, True,
            hint="Behind the curve: the paper's level and the band of our 5 seeds "
                 "(rlpr-lab reproduce) for this reading and noise")
        self._plots: list[Callable[[], None]] = []
        self.checkbox.on_update(lambda _: self._changed())

    @property
    def on(self) -> bool:
        return bool(self.checkbox.value)

    def follow(self, redraw: Callable[[], None]) -> None:
        self._plots.append(redraw)

    def forget(self, redraw: Callable[[], None]) -> None:
        if redraw in self._plots:
            self._plots.remove(redraw)

    def _changed(self) -> None:
        for redraw in list(self._plots):
            redraw()


class CurvePlot:
    """A uPlot of goal and collision shares over episodes, the reference behind them and a
    note under them. The reference is computed at the curve's own episodes (the band's test
    blocks interpolated there), so both share one episode axis; NaN draws nothing (beyond
    the measured episodes). uPlot's series are fixed at creation: the switch shows or hides
    the reference series (``show``), which also greys their legend entries."""

    def __init__(self, gui: viser.GuiApi, *, title: str, labels: tuple[str, str],
                 switch: ReferenceSwitch | None = None, visible: bool = True) -> None:
        self._series = (viser.uplot.Series(label="episodes"), *_REFERENCE_SERIES,
                        viser.uplot.Series(label=labels[0], stroke=GOAL, width=2),
                        viser.uplot.Series(label=labels[1], stroke=COLLISION, width=2))
        dummy = np.zeros(1)  # viser 1.1.1: a uPlot made with empty data never draws
        self.handle = gui.add_uplot(
            data=(dummy,) * len(self._series), series=self._shown_series((False, False)),
            bands=(viser.uplot.Band(series=(3, 1), fill=BAND_FILL),),
            scales={"x": viser.uplot.Scale(time=False, auto=True),
                    "y": viser.uplot.Scale(range=(0.0, 1.05))},
            title=title, aspect=1.6, visible=visible)
        self.note = gui.add_markdown(" ", visible=False)
        self.owns_switch = switch is None
        self.switch = ReferenceSwitch(gui) if switch is None else switch
        self.switch.follow(self.redraw)
        self._lock = threading.Lock()
        self._curve: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._reference: Reference | None = None
        self._lead = ""
        self._shown = (False, False)  # band, paper
        self._note = ""

    def _shown_series(self, shown: tuple[bool, bool]) -> tuple[viser.uplot.Series, ...]:
        band, paper = shown
        flags = (True, band, band, band, paper, True, True)
        return tuple(viser.uplot.Series(**{**s, "show": f})
                     for s, f in zip(self._series, flags, strict=True))

    def set_visible(self, visible: bool) -> None:
        self.handle.visible = visible

    def draw(self, x: np.ndarray, goal: np.ndarray, collision: np.ndarray,
             reference: Reference | None, lead: str) -> None:
        """The curve ``(x, goal, collision)`` with ``reference`` behind it; ``lead``: what
        the curve itself is (the first words of the note)."""
        with self._lock:
            self._curve, self._reference, self._lead = (x, goal, collision), reference, lead
            self._send()

    def redraw(self) -> None:
        """After the switch changed."""
        with self._lock:
            if self._curve is not None:
                self._send()

    def _send(self) -> None:
        assert self._curve is not None
        x, goal, collision = self._curve
        on, reference = self.switch.on, self._reference
        band = None if reference is None else reference.curve
        paper = None if reference is None else reference.paper
        low, mean, high = band.at(x) if band is not None else (np.full(x.shape, np.nan),) * 3
        level = np.full(x.shape, np.nan if paper is None else paper.success)
        shown = (on and band is not None, on and paper is not None)
        if shown != self._shown:
            self.handle.series = self._shown_series(shown)
            self._shown = shown
        self.handle.data = (x, low, mean, high, level, goal, collision)
        note = "" if not on or reference is None else f"{self._lead} {reference.note}"
        if note != self._note:
            self.note.content = note or " "
            self.note.visible = bool(note)
            self._note = note

    def remove(self) -> None:
        """The plot's own parts (a shared switch stays with its owner)."""
        self.switch.forget(self.redraw)
        self.handle.remove()
        self.note.remove()
        if self.owns_switch:
            self.switch.checkbox.remove()


@dataclass
class _Counts:
    episodes: int
    goals: int
    collisions: int


@dataclass
class LiveCurve:
    """A uPlot of one session's live learner, hidden until its first block. ``switch``: the
    panel's reference switch to follow (None: a checkbox of its own, in its folder)."""

    gui: viser.GuiApi
    order: float = 0.57
    switch: ReferenceSwitch | None = None
    points: list[tuple[int, float, float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.folder = self.gui.add_folder("Live learner's episodes", order=self.order,
                                          expand_by_default=True, visible=False)
        with self.folder:
            self.note = self.gui.add_markdown("")
            self.plot = CurvePlot(self.gui, title=f"share per {BLOCK} episodes (learn mode)",
                                  labels=("goal", "collision"), switch=self.switch)
        self._policy: str | None = None
        self._start: _Counts | None = None
        self._block: _Counts | None = None
        self._setting: Setting | None = None

    def show(self, frame: Frame) -> None:
        state = frame.state
        finished = state.episode - (state.status == "running")
        now = _Counts(finished, state.goals, state.collisions)
        if state.policy != self._policy or self._block is None or now.goals < self._block.goals:
            self._policy, self._start, self._block = state.policy, now, now
            self.points = []
            return
        added = self._add_block(state, now)
        setting = reference_setting(state)
        if added or (setting != self._setting and self.points):
            self._setting = setting
            self._draw(state, setting)

    def _add_block(self, state: SessionState, now: _Counts) -> bool:
        """Whether ``now`` ends a block of learn-mode episodes (then it is a new point)."""
        assert self._block is not None and self._start is not None
        done = now.episodes - self._block.episodes
        if done < BLOCK or not state.learning:
            if not state.learning:
                self._block = now  # test-mode episodes are not part of the curve
            return False
        self.points.append((now.episodes - self._start.episodes,
                            (now.goals - self._block.goals) / done,
                            (now.collisions - self._block.collisions) / done))
        self._block = now
        last = self.points[-1]
        self.note.content = (f"**{state.policy}**: {last[0]} episodes, the last {done}: "
                             f"goal **{last[1]:.0%}**, collision **{last[2]:.0%}**")
        self.folder.visible = True
        return True

    def _draw(self, state: SessionState, setting: Setting) -> None:
        """The curve with the reference of ``setting``; the band only for a learner that
        started from nothing (else its episodes here are not the runs' episodes)."""
        reference = reference_for(setting)
        if not state.policy.startswith("new learner"):
            reference = reference.without_band(
                f"this table learned before the curve began ({state.policy})")
        lead = (f"Green: this learner in learn mode, exploring (epsilon-greedy, epsilon "
                f"{state.learn.epsilon:g}), so it sits below greedy tests.")
        x, goal, collision = (np.array(column, float) for column in zip(*self.points,
                                                                         strict=True))
        self.plot.draw(x, goal, collision, reference, lead)

    def remove(self) -> None:
        self.plot.remove()
        self.folder.remove()
