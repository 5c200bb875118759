"""``rlpr-lab bench --only churn``: what the tabs that stay see while half a class leaves, then
as many join (docs/web.md, "Tabs leaving").

``rlpr-lab serve --workers 1`` (one process: every tab shares its GIL, so a pause there is
everyone's), 20 websocket tabs each learning at 50 steps/s. After a quiet window, 10 of them
close at once; later 10 new ones join at once. For each of the 10 tabs that stay and each
window, the longest wait between two frames it received (from the window's start to its
end); a figure is the median over those tabs:

* ``churn_steady_max_gap_ms``: the quiet window (nothing joins or leaves);
* ``churn_leave_max_gap_ms`` and ``churn_leave_fps`` (their mean frames/s): the window
  after the 10 closed;
* ``churn_join_max_gap_ms``: the window after the 10 new ones connected.
"""

from __future__ import annotations

import asyncio
import itertools
import statistics
import time
from typing import Any

import httpx

from bench.clients import ServedApp, Viewer, served
from bench.web import SETTLE, TAB_SPEED, _command, _wait_for_sessions

TABS, LEAVING = 20, 10


class _TimedViewer(Viewer):
    """A viewer that keeps the arrival time of every frame it counts."""

    def __init__(self) -> None:
        super().__init__()
        self.times: list[float] = []

    def _count(self, raw: bytes) -> None:
        before = self.frames
        super()._count(raw)
        if self.frames != before:
            self.times.append(time.monotonic())


def longest_wait(times: list[float], start: float, end: float) -> float:
    """Seconds of the longest stretch of ``[start, end]`` without a frame in ``times``."""
    inside = [t for t in times if start <= t <= end]
    edges = [start, *inside, end]
    return max(b - a for a, b in itertools.pairwise(edges))


async def _run(app: ServedApp, windows: tuple[float, float, float]) -> dict[str, float]:
    quiet, leave, join = windows
    stay = [_TimedViewer() for _ in range(TABS - LEAVING)]
    going = [_TimedViewer() for _ in range(LEAVING)]
    stops = {id(v): asyncio.Event() for v in stay + going}
    tasks = [asyncio.create_task(v.run(app.url, stops[id(v)])) for v in stay + going]
    async with httpx.AsyncClient(timeout=60) as http:
        for state in await _wait_for_sessions(http, app.url, TABS):
            for body in ({"command": "speed", "steps_per_second": TAB_SPEED},
                         {"command": "play"}):
                await _command(http, app.url, state["id"], body, app.presenter_token)
        for viewer in stay:
            viewer.counting = True
        await asyncio.sleep(SETTLE)
        marks = [time.monotonic()]
        await asyncio.sleep(quiet)
        marks.append(time.monotonic())
        for viewer in going:
            stops[id(viewer)].set()
        await asyncio.sleep(leave)
        marks.append(time.monotonic())
        new = [_TimedViewer() for _ in range(LEAVING)]
        for viewer in new:
            stops[id(viewer)] = asyncio.Event()
            tasks.append(asyncio.create_task(viewer.run(app.url, stops[id(viewer)])))
        await asyncio.sleep(join)
        marks.append(time.monotonic())
    for stop in stops.values():
        stop.set()
    await asyncio.gather(*tasks, return_exceptions=True)

    def median_wait(start: float, end: float) -> float:
        return 1000 * statistics.median(longest_wait(v.times, start, end) for v in stay)

    leave_rates = [sum(marks[1] <= t <= marks[2] for t in v.times) / (marks[2] - marks[1])
                   for v in stay]
    return {"churn_steady_max_gap_ms": median_wait(marks[0], marks[1]),
            "churn_leave_max_gap_ms": median_wait(marks[1], marks[2]),
            "churn_leave_fps": statistics.fmean(leave_rates),
            "churn_join_max_gap_ms": median_wait(marks[2], marks[3])}


def measure_churn(quick: bool = False) -> dict[str, float]:
    windows = (2.0, 3.0, 3.0) if quick else (4.0, 6.0, 8.0)
    with served(workers=1) as app:
        return asyncio.run(_run(app, windows))


def bench(settings: Any) -> dict[str, float]:
    """The ``churn`` entry of ``rlpr-lab bench``."""
    return measure_churn(quick=getattr(settings, "repeats", 3) == 1)
