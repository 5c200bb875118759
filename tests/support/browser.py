"""Helpers for the browser tests: one Chromium per pytest worker, of which every test takes
a fresh context (:func:`chromium`), a server for a module, where on the page a world point is
drawn, the tab's session.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import pytest
from playwright.sync_api import (
    Browser,
    BrowserContext,
    FrameLocator,
    Page,
    Playwright,
    expect,
    sync_playwright,
)

from app.web import WebSettings
from app.web.server.in_thread import (
    CHROMIUM,
    CHROMIUM_ARGS,
    HEADLESS_SHELL,
    LiveApp,
    serve_in_thread,
)
from app.web.session.session import Session

ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"
CONNECT_TIMEOUT_MS = 60_000
VIEWPORT = {"width": 1024, "height": 700}


def wait_for(condition: Callable[[], Any], timeout: float = 20.0, what: str = "") -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what or condition}")


@contextmanager
def live_server(data_dir: Path) -> Iterator[LiveApp]:
    with serve_in_thread(WebSettings(port=0, max_jobs=1, data_dir=data_dir)) as live:
        yield live


_WORKER: dict[str, Any] = {}
"""This pytest worker's Playwright and Chromium, started on first use (:func:`worker_chromium`)
and stopped before a test that is not a browser test and when the worker ends
(tests/conftest.py)."""


def worker_playwright() -> Playwright:
    """The worker's one Playwright: a second one cannot run in the same thread (code that
    starts its own, as ``bench.browser`` does, runs in a thread of its own:
    :func:`in_own_thread`)."""
    if not browser_executable().is_file():
        pytest.fail(f"browser tests need Chromium at {HEADLESS_SHELL} or {CHROMIUM} "
                    "(apt-get install -y chromium, and chromium-headless-shell where Debian "
                    "has it; bash tests/run.sh does both)")
    if "playwright" not in _WORKER:
        _WORKER["playwright"] = sync_playwright().start()
    playwright: Playwright = _WORKER["playwright"]
    return playwright


def browser_executable() -> Path:
    """The Chromium the browser tests drive: Debian's headless shell if it is installed (what
    tests/run.sh installs), else Debian's Chromium."""
    return HEADLESS_SHELL if HEADLESS_SHELL.is_file() else CHROMIUM


def worker_chromium() -> Browser:
    """The worker's one headless Chromium (launched again if it has gone). Launching one
    took 1.3 s and 2.1 core-s here, a context of a running one 0.36 s and 0.7 core-s."""
    browser: Browser | None = _WORKER.get("chromium")
    if browser is None or not browser.is_connected():
        browser = worker_playwright().chromium.launch(
            executable_path=str(browser_executable()), args=CHROMIUM_ARGS, headless=True)
        _WORKER["chromium"] = browser
    return browser


def stop_worker_browser() -> None:
    browser, playwright = _WORKER.pop("chromium", None), _WORKER.pop("playwright", None)
    if browser is not None and browser.is_connected():
        browser.close()
    if playwright is not None:
        playwright.stop()


@contextmanager
def chromium(**options: Any) -> Iterator[BrowserContext]:
    """A fresh context of the worker's Chromium (:data:`VIEWPORT` unless ``viewport=``): its
    own cookies, storage and cache, as a fresh profile would have."""
    context = worker_chromium().new_context(**{"viewport": VIEWPORT, **options})
    try:
        yield context
    finally:
        context.close()


def in_own_thread(function: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """``function(*args, **kwargs)`` in a thread of its own, for code that starts its own
    Playwright (it cannot start in the thread that runs the worker's)."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(1, thread_name_prefix="own-playwright") as pool:
        return pool.submit(function, *args, **kwargs).result()


def open_viewer(browser: BrowserContext, live: LiveApp, path: str = "") -> tuple[Page,
                                                                                   FrameLocator]:
    page = browser.new_page()
    page.goto(live.url + path)
    viewer = page.frame_locator("#viewer")
    step = viewer.get_by_role("button", name="Step", exact=True)  # not "Next step"
    expect(step).to_be_visible(timeout=CONNECT_TIMEOUT_MS)
    notice = viewer.locator(".mantine-Notification-root", has_text="Software WebGL")
    if notice.count():  # SwiftShader's notice covers the top-left corner of the scene
        notice.locator("button").click()
        expect(notice).to_have_count(0)
    return page, viewer


def open_landing(browser: BrowserContext, live: LiveApp) -> tuple[Page, FrameLocator]:
    """:func:`open_viewer` on the landing page, whose header must be RLPR Lab's."""
    page, viewer = open_viewer(browser, live)
    expect(page.locator("header h1")).to_have_text("RLPR Lab")
    return page, viewer


def state_of(live: LiveApp, session: Session) -> dict[str, Any]:
    """What /api/sessions reports for ``session``."""
    return next(s for s in sessions(live) if s["id"] == session.id)


def sessions(live: LiveApp) -> list[dict[str, Any]]:
    response = httpx.get(f"{live.url}api/sessions", timeout=10)
    response.raise_for_status()
    result: list[dict[str, Any]] = response.json()
    return result


def newest_session(live: LiveApp, known: frozenset[str] | set[str] = frozenset()) -> Session:
    """The session of the tab opened last (one not in ``known``)."""
    state = wait_for(lambda: [s for s in sessions(live) if s["id"] not in known],
                     what="the tab's session")[-1]
    session = live.context.hub.get(state["id"])
    assert session is not None
    return session


def screenshot(page: Page, name: str) -> Path:
    ARTIFACTS.mkdir(exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    page.screenshot(path=str(path))
    return path


class Projection:
    """Where world points are drawn on the page, from the tab's camera (straight down) and
    the canvas's place in the page."""

    def __init__(self, page: Page, live: LiveApp, session_id: str) -> None:
        client_id = int(session_id.removeprefix("tab-"))
        self.camera = live.context.viser_server.get_clients()[client_id].camera
        frame = page.locator("#viewer").bounding_box()
        assert frame is not None
        viewer = next(f for f in page.frames if "/viewer/" in f.url)
        left, top, width, height = viewer.evaluate(
            "() => { const r = document.querySelector('canvas').getBoundingClientRect();"
            " return [r.left, r.top, r.width, r.height]; }")
        self.rect = (frame["x"] + left, frame["y"] + top, width, height)

    def page_point(self, x: float, y: float) -> tuple[float, float]:
        lx, ly, _ = (float(v) for v in self.camera.look_at)
        half = float(self.camera.position[2]) * math.tan(float(self.camera.fov) / 2)
        left, top, width, height = self.rect
        return (left + width / 2 + (x - lx) / half * height / 2,
                top + height / 2 - (y - ly) / half * height / 2)

    def inside(self, x: float, y: float) -> bool:
        px, py = self.page_point(x, y)
        left, top, width, height = self.rect
        return left <= px <= left + width and top <= py <= top + height


def drag(page: Page, start: tuple[float, float], end: tuple[float, float],
         moves: int = 15) -> None:
    page.mouse.move(*start)
    page.mouse.down()
    for k in range(1, moves + 1):
        page.mouse.move(start[0] + (end[0] - start[0]) * k / moves,
                        start[1] + (end[1] - start[1]) * k / moves)
        page.wait_for_timeout(50)
    page.wait_for_timeout(300)
    page.mouse.up()


def touch_drag(page: Page, start: tuple[float, float], end: tuple[float, float],
               moves: int = 12) -> None:
    """One finger from ``start`` to ``end`` (Chrome DevTools touch events)."""
    cdp = page.context.new_cdp_session(page)

    def touch(kind: str, x: float, y: float) -> None:
        points = [] if kind == "touchEnd" else [{"x": x, "y": y}]
        cdp.send("Input.dispatchTouchEvent", {"type": kind, "touchPoints": points})

    touch("touchStart", *start)
    for k in range(1, moves + 1):
        page.wait_for_timeout(60)
        touch("touchMove", start[0] + (end[0] - start[0]) * k / moves,
              start[1] + (end[1] - start[1]) * k / moves)
    page.wait_for_timeout(300)
    touch("touchEnd", *end)
