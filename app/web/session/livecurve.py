"""The live learner's own curve: the share of its episodes that reach the goal or collide,
per block of :data:`BLOCK` finished episodes, as the session plays (learn mode: with
exploration, epsilon-greedy; not the greedy test blocks of a background training).

Read from the session's state in its frames (episodes started, goals, collisions of the
current learner); a new learner (adopted, loaded, a new variant) starts a new curve.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import viser

from app.web.session.session_state import Frame

BLOCK = 100


@dataclass
class _Counts:
    episodes: int
    goals: int
    collisions: int


@dataclass
class LiveCurve:
    """A uPlot of one session's live learner, hidden until its first block."""

    gui: viser.GuiApi
    order: float = 0.57
    points: list[tuple[int, float, float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.folder = self.gui.add_folder("Live learner's episodes", order=self.order,
                                          expand_by_default=True, visible=False)
        with self.folder:
            self.note = self.gui.add_markdown("")
            dummy = np.zeros(1)  # viser 1.1.1: a uPlot made with empty data never draws
            self.plot = self.gui.add_uplot(
                data=(dummy, dummy, dummy),
                series=(viser.uplot.Series(label="episodes"),
                        viser.uplot.Series(label="goal", stroke="#2f9e44", width=2),
                        viser.uplot.Series(label="collision", stroke="#e03131", width=2)),
                scales={"x": viser.uplot.Scale(time=False, auto=True),
                        "y": viser.uplot.Scale(range=(0.0, 1.05))},
                title=f"share per {BLOCK} episodes (learn mode)", aspect=1.6)
        self._policy: str | None = None
        self._start: _Counts | None = None
        self._block: _Counts | None = None

    def show(self, frame: Frame) -> None:
        state = frame.state
        finished = state.episode - (state.status == "running")
        now = _Counts(finished, state.goals, state.collisions)
        if state.policy != self._policy or self._block is None or now.goals < self._block.goals:
            self._policy, self._start, self._block = state.policy, now, now
            self.points = []
            return
        done = now.episodes - self._block.episodes
        if done < BLOCK or not state.learning:
            if not state.learning:
                self._block = now  # test-mode episodes are not part of the curve
            return
        assert self._start is not None
        self.points.append((now.episodes - self._start.episodes,
                            (now.goals - self._block.goals) / done,
                            (now.collisions - self._block.collisions) / done))
        self._block = now
        x, goal, collision = (np.array(column, float) for column in zip(*self.points,
                                                                         strict=True))
        self.plot.data = (x, goal, collision)
        last = self.points[-1]
        self.note.content = (f"**{state.policy}**: {last[0]} episodes, the last {done}: "
                             f"goal **{last[1]:.0%}**, collision **{last[2]:.0%}**")
        self.folder.visible = True

    def remove(self) -> None:
        self.folder.remove()
