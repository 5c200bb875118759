"""The README's run command: `rlpr-lab serve` starts, prints its URL, serves, stops on Ctrl+C."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from app.commands.serve import auto_workers
from app.warmup import READY_MARKER
from bench.clients import process_tree


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.slow(seconds=7)
def test_rlpr_lab_serve_starts_serves_and_stops(tmp_path: Path) -> None:
    port = _free_port()
    env = {**os.environ, "XDG_DATA_HOME": str(tmp_path)}
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--no-browser", "--port", str(port)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
        # Ctrl+C as at a terminal, whatever this process inherited (an ignored SIGINT is
        # inherited through exec, and Python then installs no KeyboardInterrupt handler);
        # its own process group, as a terminal's foreground job, so Ctrl+C can go to the group
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        start_new_session=True)
    workers: list[int] = []
    try:
        assert process.stdout is not None
        line = process.stdout.readline()  # blocks until the server says where it is
        assert f"http://127.0.0.1:{port}/" in line, line
        deadline = time.monotonic() + 30
        while True:
            try:
                health = httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=5)
                break
            except httpx.TransportError:
                assert time.monotonic() < deadline, "the server never answered"
                time.sleep(0.2)
        assert health.status_code == 200 and health.json()["world"] == "office"
        # a class gets every core by default (--workers auto)
        assert health.json()["workers"] == auto_workers(shared=False)
        page = httpx.get(f"http://127.0.0.1:{port}/", timeout=5)
        assert page.status_code == 200 and "RLPR Lab" in page.text
        workers = [pid for pid in process_tree(process.pid) if pid != process.pid]
        assert len(workers) == health.json()["workers"]
        marker = _environ(workers[0])[READY_MARKER]  # where "kernels ready" is written
        assert Path(marker).parent.is_dir()
    finally:
        # Ctrl+C at a terminal: SIGINT to every process of the foreground process group
        os.killpg(process.pid, signal.SIGINT)
        code = process.wait(timeout=30)
    rest = process.stdout.read() if process.stdout is not None else ""
    assert code == 130, rest  # interrupted, cleanly: no traceback
    assert "Traceback" not in rest
    assert "ended (exit code" not in rest, rest  # the workers were stopped, not lost
    deadline = time.monotonic() + 10
    while any(Path(f"/proc/{pid}").exists() for pid in workers):
        assert time.monotonic() < deadline, "a worker outlived the server"
        time.sleep(0.1)
    assert not Path(marker).parent.exists()  # its temporary folder went with the server


def _environ(pid: int) -> dict[str, str]:
    entries = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    return dict(e.decode().partition("=")[::2] for e in entries if b"=" in e)


@pytest.mark.parametrize("port", ["-1", "65536", "99999"])
def test_a_port_out_of_range_is_one_line_and_exit_2(
        port: str, capsys: pytest.CaptureFixture[str]) -> None:
    from app.cli import main

    assert main(["serve", "--no-browser", "--port", port]) == 2
    err = capsys.readouterr().err
    assert err == (f"rlpr-lab: error: --port: expected 0 to 65535 (0 = any free port), "
                   f"got {port}\n")
