"""Speed of the web visualiser (``rlpr-lab bench --only web``), never part of the tests.

The server runs in a subprocess of its own (so its CPU time, read from ``/proc/<pid>/stat``,
is the server's alone, with every core allowed); the viewers are plain websocket clients of
``/viewer`` speaking viser's protocol (a camera message to be counted as connected, then
zstd + msgpack frames), and a real headless Chromium for the slider latency.

Figures:

* ``web_client_fps``: frames (``/robot`` moves) one client receives while its session learns
  as fast as it can, and ``web_steps_per_s`` the learning speed meanwhile;
* ``web_slider_latency_p95_ms`` (and the median): from typing a new value into the rho
  slider's box (a keystroke sent to Chromium) until a frame showing it has been produced (the
  status line, sent in the same ``atomic()`` batch as the scene), the session learning flat out;
* ``web_20_viewers_min_fps``, ``web_20_viewers_server_cores``: 20 viewers of one
  ``--shared`` session that learns at full speed; the lowest per-viewer frame rate and the
  server's CPU use in cores;
* ``web_20_tabs_min_fps``, ``web_20_tabs_server_cores``: 20 tabs with a session each,
  playing at 50 steps/s (per-tab mode).
"""

from __future__ import annotations

import asyncio
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager
from pathlib import Path
from typing import Any

import httpx
import msgspec
import websockets
import zstandard
from viser import _messages as viser_messages

from sim.benchmark import cpu_affinity

TOKEN = "bench"
TAB_SPEED = 50.0  # steps/s of each of the 20 tabs' sessions
_SERVER = """
import sys, uvicorn
from app.web import WebSettings, create_app
settings = WebSettings(port=0, shared=sys.argv[2] == "shared", presenter_token="bench",
                       data_dir=sys.argv[3])
uvicorn.run(create_app(settings), host="127.0.0.1", port=int(sys.argv[1]), log_level="warning")
"""


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def _cpu_seconds(pid: int) -> float:
    """utime + stime of a process (Linux /proc), seconds."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@contextmanager
def _server(mode: str) -> Iterator[tuple[str, subprocess.Popen[bytes]]]:
    port = _free_port()
    with tempfile.TemporaryDirectory() as data:
        process = subprocess.Popen([sys.executable, "-c", _SERVER, str(port), mode, data])
        if hasattr(os, "sched_setaffinity"):  # `rlpr-lab bench` pins itself to one core
            os.sched_setaffinity(process.pid, range(os.cpu_count() or 1))
        url = f"http://127.0.0.1:{port}/"
        try:
            deadline = time.monotonic() + 60
            while True:
                try:
                    httpx.get(url + "api/health", timeout=1).raise_for_status()
                    break
                except httpx.HTTPError:
                    if time.monotonic() > deadline or process.poll() is not None:
                        raise RuntimeError("the web app did not start") from None
                    time.sleep(0.2)
            yield url, process
        finally:
            process.terminate()
            process.wait(15)


def _all_cores() -> AbstractContextManager[None]:
    """Let processes started here (the browser) use every core, as a user's browser does:
    ``rlpr-lab bench`` pins itself to one core for the kernel figures, and children inherit
    the mask."""
    return cpu_affinity(lambda _: range(os.cpu_count() or 1))


class _Viewer:
    """One websocket viewer; counts the frames (``/robot`` position updates) it receives."""

    def __init__(self) -> None:
        self.frames = 0
        self.counting = False
        self._decompress = zstandard.ZstdDecompressor()

    def _count(self, raw: bytes) -> None:
        size, packed = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
        inner = self._decompress.decompress(raw[16 : 16 + packed], max_output_size=size)
        for message in msgspec.msgpack.decode(inner)["messages"]:
            if message.get("type") == "SetPositionMessage" and message.get("name") == "/robot":
                self.frames += 1
                return

    async def run(self, url: str, stop: asyncio.Event) -> None:
        camera = viser_messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(7.0, 5.0, 30.0), fov=0.5, near=0.01,
            far=1000.0, image_height=700, image_width=1000, look_at=(7.0, 5.0, 0.0),
            up_direction=(0.0, 1.0, 0.0))
        async with websockets.connect(url.replace("http", "ws", 1) + "viewer", max_size=None,
                                      subprotocols=[websockets.Subprotocol("viser-v1.1.1")]) as ws:
            await ws.send(msgspec.msgpack.encode(camera.as_serializable_dict([])))
            while not stop.is_set():
                try:
                    raw = await asyncio.wait_for(ws.recv(), 0.5)
                except TimeoutError:
                    continue
                if self.counting and isinstance(raw, bytes):
                    self._count(raw)


async def _command(client: httpx.AsyncClient, url: str, session: str, body: dict[str, Any]) -> None:
    response = await client.post(f"{url}api/sessions/{session}/commands", json=body,
                                 headers={"X-Presenter-Token": TOKEN}, timeout=20)
    response.raise_for_status()


async def _watch(url: str, viewers: int, speed: float | None, seconds: float,
                 pid: int) -> dict[str, float]:
    stop = asyncio.Event()
    clients = [_Viewer() for _ in range(viewers)]
    tasks = [asyncio.create_task(c.run(url, stop)) for c in clients]
    async with httpx.AsyncClient(timeout=60) as http:
        deadline = time.monotonic() + 60
        while True:
            states = (await http.get(url + "api/sessions")).json()
            expected = 1 if any(s["id"] == "shared" for s in states) else viewers
            if len(states) >= expected or time.monotonic() > deadline:
                break
            await asyncio.sleep(0.2)
        for state in states:
            await _command(http, url, state["id"], {"command": "speed",
                                                    "steps_per_second": speed})
            await _command(http, url, state["id"], {"command": "play"})
        await asyncio.sleep(1.0)  # let it settle
        listed = (await http.get(url + "api/sessions")).json()
        before = {s["id"]: s["total_steps"] for s in listed}
        cpu0, t0 = _cpu_seconds(pid), time.monotonic()
        for client in clients:
            client.counting = True
        await asyncio.sleep(seconds)
        for client in clients:
            client.counting = False
        elapsed, cpu = time.monotonic() - t0, _cpu_seconds(pid) - cpu0
        after = (await http.get(url + "api/sessions")).json()
    stop.set()
    await asyncio.gather(*tasks, return_exceptions=True)
    rates = [c.frames / elapsed for c in clients]
    steps = sum(s["total_steps"] - before.get(s["id"], 0) for s in after)
    return {"min_frames_per_s": min(rates), "mean_frames_per_s": statistics.fmean(rates),
            "server_cores": cpu / elapsed, "steps_per_s": steps / elapsed}


# Installed once in the viewer's document: after ``__lat.expect`` is set, the first input event
# starts a requestAnimationFrame watch for that text; ``shown`` is the start of the frame *after*
# the first one that contains it, i.e. the frame with the new value has been produced (the
# conservative end: it includes that frame's render and compositing). Times are epoch ms.
_LATENCY_PROBE = """() => {
  const lat = window.__lat = {};
  const now = () => performance.timeOrigin + performance.now();
  document.addEventListener('input', () => {
    if (!lat.expect || lat.watching) return;
    lat.watching = true;
    const look = () => {
      if (document.body.innerText.includes(lat.expect)) {
        requestAnimationFrame(() => { lat.shown = now(); });
        return;
      }
      requestAnimationFrame(look);
    };
    requestAnimationFrame(look);
  }, true);
}"""


def _slider_latency(url: str, trials: int, speed: float | None = None) -> list[float]:
    """Milliseconds from typing a new rho into its box (a keystroke sent to Chromium) until a
    frame showing the new value has been produced, while the session plays at ``speed``.

    The new value is sent on typing; it shows in the status line, which goes out in the same
    ``atomic()`` batch as the scene. Focusing and selecting the box (Playwright's actionability
    waits, which poll animation frames) happen before the clock starts; Enter, which commits
    the same value, after it stops.
    """
    from playwright.sync_api import sync_playwright

    from app.web.live import CHROMIUM, CHROMIUM_ARGS

    latencies: list[float] = []
    with _all_cores(), sync_playwright() as playwright, tempfile.TemporaryDirectory() as profile:
        context = playwright.chromium.launch_persistent_context(
            profile, executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True,
            viewport={"width": 1024, "height": 700})
        page = context.new_page()
        page.goto(url)
        viewer = page.frame_locator("#viewer")
        viewer.get_by_role("button", name="Step").wait_for(timeout=60_000)
        session = httpx.get(url + "api/sessions").json()[0]["id"]
        for body in ({"command": "speed", "steps_per_second": speed}, {"command": "play"}):
            httpx.post(f"{url}api/sessions/{session}/commands", json=body, timeout=10)
        frame = next(f for f in page.frames if "/viewer" in f.url)
        frame.evaluate(_LATENCY_PROBE)
        box = viewer.get_by_text("rho (holes)", exact=True).locator(
            "xpath=ancestor::*[contains(@class, 'Flex-root')][1]").locator("input").last
        time.sleep(1.0)  # let the flat-out stream settle
        for k in range(trials):
            rho = 10 + k % 20  # never the value already shown
            box.select_text()
            frame.evaluate("(text) => { if (document.body.innerText.includes(text)) "
                           "throw new Error(`already on the page: ${text}`); "
                           "const l = window.__lat; l.watching = false; "
                           "delete l.shown; l.expect = text; }", f"rho {rho} ·")
            start = 1000 * time.time()
            page.keyboard.insert_text(str(rho))
            frame.wait_for_function("() => window.__lat.shown !== undefined", timeout=10_000)
            latencies.append(frame.evaluate("() => window.__lat.shown") - start)
            box.press("Enter")
        context.close()
    return latencies


def measure_web(quick: bool = False) -> dict[str, float]:
    """All the figures (quick: shorter windows, fewer slider moves)."""
    seconds = 3.0 if quick else 8.0
    results: dict[str, float] = {}
    with _server("tabs") as (url, process):
        one = asyncio.run(_watch(url, 1, None, seconds, process.pid))
        results["web_client_fps"] = one["min_frames_per_s"]
        results["web_steps_per_s"] = one["steps_per_s"]
        results["web_one_client_server_cores"] = one["server_cores"]
    with _server("tabs") as (url, _):
        latencies = sorted(_slider_latency(url, 10 if quick else 40))
        results["web_slider_latency_median_ms"] = statistics.median(latencies)
        results["web_slider_latency_p95_ms"] = latencies[max(0, round(0.95 * len(latencies)) - 1)]
    with _server("shared") as (url, process):
        shared = asyncio.run(_watch(url, 20, None, seconds, process.pid))
        results["web_20_viewers_min_fps"] = shared["min_frames_per_s"]
        results["web_20_viewers_server_cores"] = shared["server_cores"]
    with _server("tabs") as (url, process):
        tabs = asyncio.run(_watch(url, 20, TAB_SPEED, seconds, process.pid))
        results["web_20_tabs_min_fps"] = tabs["min_frames_per_s"]
        results["web_20_tabs_server_cores"] = tabs["server_cores"]
    return results


def bench(settings: Any) -> dict[str, float]:
    """The ``web`` entry of ``rlpr-lab bench`` (``--quick``: one repeat = quick windows)."""
    return measure_web(quick=getattr(settings, "repeats", 3) == 1)
