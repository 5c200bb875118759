"""Where a frame's server time goes: a lap timer kept per view of a :class:`SessionView`.

``costs.start()`` opens a frame, ``costs.lap("rays")`` charges the time since the last lap to
the rays view, ``costs.end()`` closes the frame. Totals are nanoseconds of CPU time of the
thread that paints (``time.thread_time_ns``, ~0.25 µs a lap: waits for the GIL are not
counted, so the figures do not depend on what other threads do); ``per_frame_us()`` gives the
mean microseconds per frame and view. ``rlpr-lab bench --only frames`` reports them.
"""

from __future__ import annotations

import threading
import time

PARTS = ("frame", "robot", "trail", "pieces", "rays", "regions", "q_map", "traces", "status",
         "chips", "q_bars", "learning", "controls", "curve")
"""The views a frame is charged to, in the order a frame draws them. ``frame`` is building the
frame in the session thread (copies of what the learner shows); ``curve`` is the learning
curve's updates (not per frame: once per test block of a background training)."""


class FrameCosts:
    """Running totals of the time each view of one session takes per frame."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._totals: dict[str, int] = dict.fromkeys(PARTS, 0)
        self.frames = 0
        self._mark = 0

    def start(self) -> None:
        self._mark = time.thread_time_ns()

    def lap(self, part: str) -> None:
        now = time.thread_time_ns()
        self._totals[part] = self._totals.get(part, 0) + now - self._mark
        self._mark = now

    def end(self) -> None:
        self.frames += 1

    def add(self, part: str, nanoseconds: int) -> None:
        """Charge time measured elsewhere (the frame build, a curve update) to ``part``."""
        with self._lock:
            self._totals[part] = self._totals.get(part, 0) + nanoseconds

    def total_ns(self) -> int:
        return sum(self._totals.values())

    def per_frame_us(self) -> dict[str, float]:
        """Mean microseconds per frame of each part (0 before the first frame)."""
        frames = max(self.frames, 1)
        return {part: ns / 1000 / frames for part, ns in self._totals.items()}

    def reset(self) -> None:
        with self._lock:
            self._totals = dict.fromkeys(PARTS, 0)
            self.frames = 0
