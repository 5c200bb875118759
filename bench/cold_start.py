"""A cold ``rlpr-lab serve`` (issue 31: the page within 5 s, the robot moving within 15 s).

``python -m bench.cold_start [--runs N] [--json]`` starts ``serve --no-browser --workers 1``
with an empty numba cache of its own (``NUMBA_CACHE_DIR``, so this machine's cache is left
alone: a fresh install compiles everything), and measures from the start of the command:

* ``cold_page_s``: the landing page answers 200;
* ``cold_panel_s``: a headless Chromium tab shows its panel (the "Step" button);
* ``cold_robot_s``: after a press of "Play" there, the tab's session has taken a step.

Not part of ``rlpr-lab bench``: one run compiles every kernel from nothing (half a minute
or more), and the numbers depend on what else the machine does (print ``uptime`` beside
them). Not run by the tests for the same reason; the server side it measures is tested in
``tests/app/test_warmup.py`` and ``tests/browser/test_pages.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

TIMEOUT_S = 300.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _until(check: object, what: str, start: float) -> float:
    """Seconds since ``start`` when ``check()`` first holds (polled every 0.1 s)."""
    while time.monotonic() - start < TIMEOUT_S:
        try:
            if check():  # type: ignore[operator]
                return time.monotonic() - start
        except httpx.TransportError:
            pass
        time.sleep(0.1)
    raise TimeoutError(f"{what}: not within {TIMEOUT_S:g} s")


def cold_start() -> dict[str, float]:
    """One cold start, measured as the module docstring says."""
    from playwright.sync_api import sync_playwright

    from app.web.server.in_thread import CHROMIUM, CHROMIUM_ARGS

    port = _free_port()
    url = f"http://127.0.0.1:{port}/"
    with tempfile.TemporaryDirectory(prefix="rlpr-cold-") as folder:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(folder) / "numba"),
               "XDG_DATA_HOME": str(Path(folder) / "data")}
        start = time.monotonic()
        server = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "serve", "--no-browser", "--port", str(port),
             "--workers", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
            start_new_session=True)
        try:
            page_s = _until(lambda: httpx.get(url, timeout=2).status_code == 200, "the page",
                            start)
            with sync_playwright() as playwright:
                browser = playwright.chromium.launch(executable_path=str(CHROMIUM),
                                                     args=CHROMIUM_ARGS, headless=True)
                page = browser.new_page(viewport={"width": 1024, "height": 700})
                page.goto(url)
                viewer = page.frame_locator("#viewer")
                viewer.get_by_role("button", name="Step", exact=True).wait_for(
                    timeout=TIMEOUT_S * 1000)
                panel_s = time.monotonic() - start
                viewer.get_by_role("button", name="Play", exact=True).click()
                robot_s = _until(lambda: any(s["total_steps"] > 0 for s in httpx.get(
                    url + "api/sessions", timeout=5).json()), "a step", start)
                browser.close()
        finally:
            os.killpg(server.pid, signal.SIGINT)
            server.wait(timeout=30)
    return {"cold_page_s": page_s, "cold_panel_s": panel_s, "cold_robot_s": robot_s}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.cold_start", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=3, help="cold starts, one after the other")
    parser.add_argument("--json", action="store_true", help="end with one line of JSON")
    args = parser.parse_args(argv)
    runs = []
    for k in range(args.runs):
        run = cold_start()
        runs.append(run)
        load = os.getloadavg()[0]
        print(f"run {k + 1}: " + ", ".join(f"{name} {value:.1f}" for name, value in run.items())
              + f" (load {load:.2f})", flush=True)
    if args.json:
        print(json.dumps({name: [run[name] for run in runs] for name in runs[0]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
