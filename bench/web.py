"""Speed of the web visualiser (``rlpr-lab bench --only web``), never part of the tests.

The server is ``rlpr-lab serve`` in a subprocess (:mod:`bench.clients`: its CPU time
read from ``/proc`` for the whole process tree, every core allowed); the viewers are plain
websocket clients of ``/viewer`` speaking viser's protocol, and a real headless Chromium
(:mod:`bench.browser`) for the slider latency and the time to the first frame.

Figures:

* ``web_client_fps``: frames (``/robot`` moves) one client receives while its session learns
  as fast as it can, and ``web_steps_per_s`` the learning speed meanwhile;
* ``web_slider_latency_p95_ms`` (and the median): from typing a new value into the rho
  slider's box (a keystroke sent to Chromium) until a frame showing it has been produced;
  ``web_slider_server_median_ms`` the server's part: from the browser's websocket sending
  the value to it receiving the first batch that shows it;
* ``web_first_frame_s``: from opening the landing page in a fresh Chromium to the first drawn
  frame of the scene; ``web_first_frame_repeat_s`` the same on a second visit (cached);
* ``web_20_viewers_min_fps``, ``web_20_viewers_server_cores``: 20 viewers of one
  ``--shared`` session that learns at full speed; the lowest per-viewer frame rate and the
  server's CPU use in cores;
* ``web_20_tabs_min_fps``, ``web_20_tabs_server_cores`` (and ``_steps_per_s``,
  ``_server_us_per_frame``): 20 tabs with a session each, playing at 50 steps/s;
* ``web_40_tabs_min_fps``, ``web_40_tabs_workers2_min_fps``: 40 such tabs on one process
  and with ``--workers 2``; ``web_40_tabs_workers_ratio`` the second over the first, and
  ``web_40_tabs_workers_ratio_ceiling`` the most that ratio can be: no tab gets more than the
  served app's frame rate (30 frames/s), so over one process's rate;
* ``web_viewers_lost``: websocket viewers, over all these runs, whose connection ended
  before the run did (each is warned about with its error; its frames count as received,
  so a lost viewer lowers the minimum of its run).
"""

from __future__ import annotations

import asyncio
import statistics
import sys
import time
from typing import Any

import httpx

from app.web.server.settings import WebSettings
from bench.browser import first_frame_seconds, slider_latency
from bench.clients import ServedApp, Viewer, served, tree_cpu_seconds

FRAME_RATE: float = WebSettings.model_fields["frame_rate"].default
"""Frames/s a tab gets at most from the served app (``WebSettings.frame_rate``, 30)."""

TAB_SPEED = 50.0  # steps/s of each tab's session
SETTLE = 3.0  # s between starting to play and counting (the frame clock finds its rate)


async def _command(client: httpx.AsyncClient, url: str, session: str, body: dict[str, Any],
                   token: str) -> None:
    response = await client.post(f"{url}api/sessions/{session}/commands", json=body,
                                 headers={"X-Presenter-Token": token}, timeout=30)
    response.raise_for_status()


async def _wait_for_sessions(http: httpx.AsyncClient, url: str,
                             viewers: int) -> list[dict[str, Any]]:
    deadline = time.monotonic() + 90
    while True:
        states: list[dict[str, Any]] = (await http.get(url + "api/sessions")).json()
        expected = 1 if any(s["id"] == "shared" for s in states) else viewers
        if len(states) >= expected or time.monotonic() > deadline:
            return states
        await asyncio.sleep(0.2)


async def _watch(app: ServedApp, viewers: int, speed: float | None,
                 seconds: float) -> dict[str, float]:
    """``viewers`` websocket viewers; every session plays at ``speed``; frames counted over
    ``seconds`` after a settling time."""
    url, stop = app.url, asyncio.Event()
    clients = [Viewer() for _ in range(viewers)]
    tasks = [asyncio.create_task(c.run(url, stop)) for c in clients]
    async with httpx.AsyncClient(timeout=60) as http:
        states = await _wait_for_sessions(http, url, viewers)
        for state in states:
            await _command(http, url, state["id"], {"command": "speed",
                                                    "steps_per_second": speed},
                           app.presenter_token)
            await _command(http, url, state["id"], {"command": "play"}, app.presenter_token)
        await asyncio.sleep(SETTLE)
        before = {s["id"]: s["total_steps"] for s in (await http.get(url + "api/sessions")).json()}
        cpu0, t0 = tree_cpu_seconds(app.process.pid), time.monotonic()
        for client in clients:
            client.counting = True
        await asyncio.sleep(seconds)
        for client in clients:
            client.counting = False
        elapsed, cpu = time.monotonic() - t0, tree_cpu_seconds(app.process.pid) - cpu0
        after = (await http.get(url + "api/sessions")).json()
    stop.set()
    await asyncio.gather(*tasks, return_exceptions=True)
    rates = [c.frames / elapsed for c in clients]
    steps = sum(s["total_steps"] - before.get(s["id"], 0) for s in after)
    lost = [c.error for c in clients if c.error is not None]
    if lost:  # counted in the minimum as the frames they got: say why they got so few
        print(f"rlpr-lab bench: {len(lost)} of {viewers} viewers lost their connection; "
              f"the first: {lost[0]}", file=sys.stderr)
    starved = sum(1 for c in clients if c.error is None and c.frames == 0)
    if starved:  # connected all along, and not one frame: a frozen tab, not a lost one
        print(f"rlpr-lab bench: {starved} of {viewers} viewers stayed connected and got no "
              "frame", file=sys.stderr)
    return {"min_frames_per_s": min(rates), "mean_frames_per_s": statistics.fmean(rates),
            "viewers_lost": float(len(lost)),
            "server_cores": cpu / elapsed, "steps_per_s": steps / elapsed,
            "server_us_per_frame": cpu * 1e6 / max(1, sum(c.frames for c in clients))}


def _tabs(count: int, workers: int, seconds: float) -> dict[str, float]:
    with served(workers=workers) as app:
        return asyncio.run(_watch(app, count, TAB_SPEED, seconds))


def measure_web(quick: bool = False) -> dict[str, float]:
    """All the figures (quick: shorter windows, fewer slider moves)."""
    seconds = 3.0 if quick else 8.0
    results: dict[str, float] = {}
    runs: list[dict[str, float]] = []  # the websocket viewers' runs
    with served() as app:
        one = asyncio.run(_watch(app, 1, None, seconds))
        runs.append(one)
        results["web_client_fps"] = one["min_frames_per_s"]
        results["web_steps_per_s"] = one["steps_per_s"]
        results["web_one_client_server_cores"] = one["server_cores"]
    with served() as app:
        times = slider_latency(app.url, 10 if quick else 40)
        latencies = sorted(times.total)
        results["web_slider_latency_median_ms"] = statistics.median(latencies)
        results["web_slider_latency_p95_ms"] = latencies[max(0, round(0.95 * len(latencies)) - 1)]
        matched = [ms for ms in times.server if ms is not None]
        if matched:
            results["web_slider_server_median_ms"] = statistics.median(matched)
    with served() as app:
        results.update(first_frame_seconds(app.url))
    with served(shared=True) as app:
        shared = asyncio.run(_watch(app, 20, None, seconds))
        runs.append(shared)
        results["web_20_viewers_min_fps"] = shared["min_frames_per_s"]
        results["web_20_viewers_server_cores"] = shared["server_cores"]
    tabs = _tabs(20, 1, seconds)
    runs.append(tabs)
    results["web_20_tabs_min_fps"] = tabs["min_frames_per_s"]
    results["web_20_tabs_server_cores"] = tabs["server_cores"]
    results["web_20_tabs_steps_per_s"] = tabs["steps_per_s"]
    results["web_20_tabs_server_us_per_frame"] = tabs["server_us_per_frame"]
    for workers, key in ((1, "web_40_tabs"), (2, "web_40_tabs_workers2")):
        forty = _tabs(40, workers, seconds)
        runs.append(forty)
        results[f"{key}_min_fps"] = forty["min_frames_per_s"]
        results[f"{key}_mean_fps"] = forty["mean_frames_per_s"]
        results[f"{key}_server_cores"] = forty["server_cores"]
    one_process = max(results["web_40_tabs_min_fps"], 1e-9)
    results["web_40_tabs_workers_ratio"] = results["web_40_tabs_workers2_min_fps"] / one_process
    results["web_40_tabs_workers_ratio_ceiling"] = FRAME_RATE / one_process
    results["web_viewers_lost"] = sum(run["viewers_lost"] for run in runs)
    return results


def bench(settings: Any) -> dict[str, float]:
    """The ``web`` entry of ``rlpr-lab bench`` (``--quick``: one repeat = quick windows)."""
    return measure_web(quick=getattr(settings, "repeats", 3) == 1)
