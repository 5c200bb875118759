"""Fair frames: every session of a process paints through one :class:`FrameClock`.

The clock does two things.

* **Turns.** A session paints a frame (builds it and hands it to viser) only in its turn:
  first come, first served, one at a time. Painting is pure Python under one GIL, so doing
  it one at a time costs no throughput; in order, it means that when the server is short of
  time every session waits the same, and none can starve (a thread that happens to win the
  GIL more often used to get 30 frames/s while others froze).
* **One rate for all.** Every session asks for its next frame ``interval`` seconds after
  its last one began, with the same ``interval`` for all. The clock watches how late frames
  are painted (the time from when a frame was due to when its turn came, as a fraction of
  the interval). Late by more than :data:`LATE` on average over half a second while the
  process is busy means it cannot keep up, and the rate goes down by :data:`SLOWER`; on
  time (less than :data:`ON_TIME`), or not busy, and it creeps back up by :data:`FASTER`, to
  at most ``max_rate``. So when the server cannot give every tab ``max_rate`` frames/s,
  every tab gets the same lower rate, and the slack it leaves keeps learning (stepped by
  wall clock, never waiting for a frame) at its speed. ``reduced`` says so; the panel shows
  it.
* **Busy** means the process used at least :data:`BUSY` of a core over the window, or the
  turn was held that much of it (painting that waits, not computes). Lateness alone is not
  enough: many sessions whose frames fall due together queue for the turn, and are late,
  while the core still has room. Measured with 40 tabs on one process, the rate fell to
  1-2 frames/s with the server at 0.7 of its core and learning behind (docs/web.md).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable

LATE = 0.3
"""Mean lateness (fraction of the interval) above which the rate goes down."""
ON_TIME = 0.1
"""Mean lateness below which the rate goes up again."""
SLOWER, FASTER = 0.85, 1.06
BUSY = 0.9
"""Share of a core (process CPU time, or the turn held) from which late frames mean overload."""
WINDOW = 0.5  # s between rate decisions
MIN_RATE = 1.0  # frames/s: never slower than this


class FrameClock:
    """Turns and the common frame rate of the sessions of one process."""

    def __init__(self, max_rate: float = 30.0, *, adaptive: bool = True) -> None:
        self.max_rate = float(max_rate)
        self._rate = self.max_rate
        self._adaptive = adaptive
        self._lock = threading.Lock()
        self._busy = False
        self._waiters: deque[threading.Event] = deque()
        self._window_start = time.monotonic()
        self._lateness = 0.0
        self._painted = 0
        self._held = 0.0  # s the turn was held in this window
        self._cpu_start = time.process_time()
        self.frames = 0  # painted, all sessions

    @property
    def rate(self) -> float:
        """Frames per second every session gets now."""
        return self._rate

    @property
    def interval(self) -> float:
        return 1.0 / self._rate

    @property
    def reduced(self) -> bool:
        return self._rate < 0.95 * self.max_rate

    def paint(self, due: float, draw: Callable[[], None]) -> None:
        """Wait for the turn, then ``draw()``; ``due`` (``time.monotonic``) is when the
        frame was due, for the lateness the rate follows."""
        self._acquire()
        start = time.monotonic()
        try:
            draw()
        finally:
            self._release(start - due, time.monotonic() - start)

    def _acquire(self) -> None:
        with self._lock:
            if not self._busy:
                self._busy = True
                return
            turn = threading.Event()
            self._waiters.append(turn)
        turn.wait()  # _release hands the turn over: still busy

    def _release(self, late: float, held: float) -> None:
        with self._lock:
            self.frames += 1
            self._held += held
            self._account(max(0.0, late))
            if self._waiters:
                self._waiters.popleft().set()
            else:
                self._busy = False

    def _account(self, late: float) -> None:
        """Under the lock: lateness as a fraction of the interval; a rate decision every
        :data:`WINDOW` seconds."""
        self._lateness += late * self._rate
        self._painted += 1
        now = time.monotonic()
        if now - self._window_start < WINDOW:
            return
        mean = self._lateness / self._painted
        cpu = time.process_time()
        span = now - self._window_start
        busy = max(cpu - self._cpu_start, self._held) >= BUSY * span
        if self._adaptive:
            if mean > LATE and busy:
                self._rate = max(MIN_RATE, self._rate * SLOWER)
            elif mean < ON_TIME or not busy:
                self._rate = min(self.max_rate, self._rate * FASTER)
        self._window_start, self._lateness, self._painted = now, 0.0, 0
        self._held, self._cpu_start = 0.0, cpu
