"""Where a frame's server time goes (``rlpr-lab bench --only frames``), never part of the tests.

One tab's session (per-tab mode, the office world, default views) plays at a given speed on a
bare viser server in this process; one websocket viewer, in a child process so its work is
not counted, receives the frames. Each view's CPU time per frame comes from the view's lap
timer (:mod:`app.web.scene.framecost`); ``send`` is the CPU time of viser's event-loop thread
(serialising and sending the messages) per frame; ``stepping`` that of the session's steps.

Figures (microseconds of server CPU per frame, and frames/s), at 50 steps/s (``frame_us_*``)
and flat out (``frame_flat_us_total``, ``frame_flat_us_send``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import Any

import viser

from app.web.scene.framecost import PARTS
from app.web.scene.world_scene import configure_viewer
from app.web.server.hub import SessionHub
from app.web.server.main import new_viser_server
from app.web.server.settings import WebSettings
from app.web.server.viserguard import relay_key
from app.web.session.inbox import Play, SetSpeed
from app.web.session.job_pool import JobPool
from app.web.session.session import Session
from app.web.session.world_view import load_world_view

_VIEWER = """
import asyncio, os, sys
from bench.clients import Viewer
from app.web.server.viserguard import RELAY_HEADER

async def main() -> None:
    stop = asyncio.Event()
    viewer = Viewer({RELAY_HEADER: os.environ["RLPR_RELAY_KEY"]})
    task = asyncio.create_task(viewer.run(sys.argv[1], stop))
    await asyncio.sleep(float(sys.argv[2]))
    stop.set()
    await task

asyncio.run(main())
"""


def _thread_cpu_seconds(thread: threading.Thread | None) -> float:
    """CPU time of one thread of this process (Linux /proc), seconds."""
    if thread is None or thread.native_id is None:
        return 0.0
    try:
        stat = Path(f"/proc/self/task/{thread.native_id}/stat").read_text()
    except OSError:
        return 0.0
    fields = stat.rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _viser_thread(server: viser.ViserServer) -> threading.Thread | None:
    # private in viser 1.1.1: the thread running its event loop (what serialises and sends)
    thread = getattr(getattr(server, "_websock_server", None), "_server_thread", None)
    return thread if isinstance(thread, threading.Thread) else None


def _session_thread(session: Session) -> threading.Thread | None:
    thread = getattr(session, "_thread", None)
    return thread if isinstance(thread, threading.Thread) else None


def _one_run(speed: float | None, seconds: float) -> dict[str, float]:
    warnings.filterwarnings("ignore", message="Queued a .* on a closed connection")
    world = load_world_view("office")
    server = new_viser_server()
    configure_viewer(server, world.arrays.bounds)
    jobs = JobPool(1)
    hub = SessionHub(server, world, WebSettings(port=0), jobs=jobs)
    server.on_client_connect(hub.on_connect)
    server.on_client_disconnect(hub.on_disconnect)
    url = f"http://127.0.0.1:{server.get_port()}/"
    env = {**os.environ, "PYTHONPATH": os.getcwd(), "RLPR_RELAY_KEY": relay_key(server) or ""}
    viewer = subprocess.Popen([sys.executable, "-c", _VIEWER, url, str(seconds + 30)], env=env)
    try:
        return _measure(hub, server, speed, seconds)
    finally:
        viewer.terminate()
        viewer.wait(10)
        hub.close()
        jobs.close()
        server.stop()


def _measure(hub: SessionHub, server: viser.ViserServer, speed: float | None,
             seconds: float) -> dict[str, float]:
    deadline = time.monotonic() + 60
    while not hub.sessions():
        if time.monotonic() > deadline:
            raise RuntimeError("the viewer did not connect")
        time.sleep(0.1)
    session = hub.sessions()[0]
    view = hub.view(session.id)
    assert view is not None
    session.send(SetSpeed(speed))
    session.send(Play()).result(10)
    time.sleep(2.0)  # settle: the first frames draw the whole scene
    view.costs.reset()
    send0, step0 = _thread_cpu_seconds(_viser_thread(server)), _session_thread_cpu(session)
    t0 = time.monotonic()
    time.sleep(seconds)
    elapsed = time.monotonic() - t0
    per_frame = view.costs.per_frame_us()
    frames = max(view.costs.frames, 1)
    send = (_thread_cpu_seconds(_viser_thread(server)) - send0) * 1e6 / frames
    session_cpu = (_session_thread_cpu(session) - step0) * 1e6 / frames
    views = sum(per_frame[p] for p in PARTS if p not in ("frame", "curve"))
    result = {f"frame_us_{part}": per_frame[part] for part in PARTS if part != "curve"}
    result.update({
        "frame_us_views": views,
        "frame_us_send": send,
        # the session thread's CPU per frame, less what it spends painting when it paints
        "frame_us_session_thread": session_cpu,
        "frame_us_total": views + per_frame["frame"] + send,
        "frames_per_s": view.costs.frames / elapsed,
    })
    return result


def _session_thread_cpu(session: Session) -> float:
    return _thread_cpu_seconds(_session_thread(session))


def measure_frames(quick: bool = False) -> dict[str, float]:
    """Per-view costs at 50 steps/s, and the totals flat out."""
    seconds = 4.0 if quick else 10.0
    results = _one_run(50.0, seconds)
    flat = _one_run(None, seconds)
    results["frame_flat_us_total"] = flat["frame_us_total"]
    results["frame_flat_us_send"] = flat["frame_us_send"]
    results["frame_flat_frames_per_s"] = flat["frames_per_s"]
    return results


def bench(settings: Any) -> dict[str, float]:
    """The ``frames`` entry of ``rlpr-lab bench``."""
    return measure_frames(quick=getattr(settings, "repeats", 3) == 1)
