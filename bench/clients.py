"""What the web benchmarks share: the server in a subprocess, websocket viewers, process figures.

The server runs as ``rlpr-lab serve`` would (``python -m app.cli serve``, with ``--workers``
when asked), in a process of its own with every core allowed (``rlpr-lab bench`` pins itself
to one); its CPU time, memory, threads and open files are read from ``/proc`` for the whole
process tree (the front and its workers). A viewer is a plain websocket client of
``/viewer`` speaking viser's protocol: a camera message to be counted as connected, then
zstd + msgpack frames; a frame is a ``/robot`` position update.
"""

from __future__ import annotations

import asyncio
import os
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx
import msgspec
import websockets
import zstandard
from viser import _messages as viser_messages


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def _children(pid: int) -> list[int]:
    """The child processes of ``pid``, whichever of its threads started them (each thread
    lists its own in ``/proc/<pid>/task/<tid>/children``: the workers of ``--workers`` are
    started from a thread of the front)."""
    found: list[int] = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            found += [int(p) for p in (task / "children").read_text().split()]
        except OSError:
            continue
    return found


def process_tree(pid: int) -> list[int]:
    """``pid`` and all its descendants (Linux /proc)."""
    found, todo = [], [pid]
    while todo:
        current = todo.pop()
        found.append(current)
        todo.extend(_children(current))
    return found


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (Linux /proc), seconds; 0 for one that has gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def tree_cpu_seconds(pid: int) -> float:
    return sum(cpu_seconds(p) for p in process_tree(pid))


@dataclass(frozen=True)
class Usage:
    """Memory, threads and open files of a process tree."""

    rss_bytes: int
    threads: int
    fds: int
    processes: int


def usage(pid: int) -> Usage:
    rss = threads = fds = 0
    pids = process_tree(pid)
    for p in pids:
        try:
            status = Path(f"/proc/{p}/status").read_text()
            fds += len(os.listdir(f"/proc/{p}/fd"))
        except OSError:
            continue
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        rss += int(fields["VmRSS"].split()[0]) * 1024
        threads += int(fields["Threads"])
    return Usage(rss, threads, fds, len(pids))


@dataclass
class ServedApp:
    url: str
    process: subprocess.Popen[bytes]
    log: Path  # the server's stderr (and stdout)
    data_dir: Path
    presenter_token: str = ""  # shared mode: what the server printed


def _printed_presenter_token(log: Path) -> str:
    for _ in range(50):
        for line in log.read_text(errors="replace").splitlines():
            if "presenter token:" in line:
                return line.rsplit("presenter token:", 1)[1].strip()
        time.sleep(0.1)
    raise RuntimeError("the server did not print its presenter token")


@contextmanager
def served(*, shared: bool = False, workers: int | None = None,
           start_timeout: float = 90.0) -> Iterator[ServedApp]:
    """``rlpr-lab serve`` on a free loopback port in a subprocess (own data folder), with
    ``--workers workers`` (None: the default, ``auto``)."""
    port = free_port()
    with tempfile.TemporaryDirectory() as folder:
        data, log = Path(folder) / "data", Path(folder) / "server.log"
        command = [sys.executable, "-m", "app.cli", "serve", "--no-browser", "--port", str(port),
                   "--data-dir", str(data)]
        if workers is not None:
            command += ["--workers", str(workers)]
        if shared:
            command.append("--shared")
        with log.open("wb") as sink:
            process = subprocess.Popen(command, stdout=sink, stderr=subprocess.STDOUT)
        if hasattr(os, "sched_setaffinity"):  # `rlpr-lab bench` pins itself to one core
            os.sched_setaffinity(process.pid, range(os.cpu_count() or 1))
        app = ServedApp(f"http://127.0.0.1:{port}/", process, log, data)
        try:
            _wait_until_up(app, start_timeout)
            if shared:
                app.presenter_token = _printed_presenter_token(log)
            yield app
        finally:
            process.terminate()
            try:
                process.wait(20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(5)


def _wait_until_up(app: ServedApp, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while True:
        try:
            health = httpx.get(app.url + "api/health", timeout=2)
            if health.status_code == 200:
                return
        except httpx.HTTPError:
            pass
        if time.monotonic() > deadline or app.process.poll() is not None:
            tail = app.log.read_text(errors="replace")[-2000:] if app.log.exists() else ""
            raise RuntimeError(f"the web app did not start:\n{tail}")
        time.sleep(0.2)


def camera_message() -> bytes:
    camera = viser_messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(7.0, 5.0, 30.0), fov=0.5, near=0.01,
        far=1000.0, image_height=700, image_width=1000, look_at=(7.0, 5.0, 0.0),
        up_direction=(0.0, 1.0, 0.0))
    return msgspec.msgpack.encode(camera.as_serializable_dict([]))


def unpack_batch(raw: bytes, decompressor: zstandard.ZstdDecompressor | None = None) -> bytes:
    """One websocket message of viser's server, unpacked: two little-endian uint64 sizes
    (unpacked, packed), then a zstd frame of msgpack."""
    size, packed = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
    decompressor = decompressor or zstandard.ZstdDecompressor()
    return decompressor.decompress(raw[16 : 16 + packed], max_output_size=size)


class Viewer:
    """One websocket viewer; counts the frames (``/robot`` position updates) it receives.
    ``error`` says why its connection ended before it was told to stop (None while it did
    not): such a viewer counts no more frames."""

    def __init__(self, headers: dict[str, str] | None = None) -> None:
        # e.g. the relay key, for a viser port (app/web/server/viserguard)
        self.headers = headers or {}
        self.frames = 0
        self.counting = False
        self.connected = asyncio.Event()
        self.error: str | None = None
        self._decompress = zstandard.ZstdDecompressor()

    def _count(self, raw: bytes) -> None:
        inner = unpack_batch(raw, self._decompress)
        for message in msgspec.msgpack.decode(inner)["messages"]:
            if message.get("type") == "SetPositionMessage" and message.get("name") == "/live/robot":
                self.frames += 1
                return

    async def run(self, url: str, stop: asyncio.Event) -> None:
        try:
            await self._run(url, stop)
        except (OSError, websockets.WebSocketException, TimeoutError) as error:
            self.error = f"{type(error).__name__}: {error}"

    async def _run(self, url: str, stop: asyncio.Event) -> None:
        async with websockets.connect(url.replace("http", "ws", 1) + "viewer", max_size=None,
                                      additional_headers=self.headers,
                                      subprotocols=[websockets.Subprotocol("viser-v1.1.1")]) as ws:
            await ws.send(camera_message())
            self.connected.set()
            while not stop.is_set():
                try:
                    raw = await asyncio.wait_for(ws.recv(), 0.5)
                except TimeoutError:
                    continue
                if self.counting and isinstance(raw, bytes):
                    self._count(raw)
