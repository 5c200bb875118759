"""The web benchmarks that drive a real headless Chromium (Debian's, through Playwright).

* :func:`slider_latency`: milliseconds from typing a new rho into its box until a frame
  showing it has been produced, and the server's part of it (docs/web.md, "Slider latency");
* :func:`first_frame_seconds`: from opening the landing page to the first drawn frame of the
  scene, in a fresh browser profile and again on a second visit (the viser client then comes
  from the browser's cache: ``/viewer/`` answers ``304 Not Modified``).

The browser may use every core (``rlpr-lab bench`` pins only itself).
"""

from __future__ import annotations

import tempfile
import time
from typing import Any, NamedTuple

import httpx
import zstandard

from bench.clients import unpack_batch
from bench.simulator import all_cores


def _browser(playwright: Any, profile: str) -> Any:
    from app.web.server.in_thread import CHROMIUM, CHROMIUM_ARGS

    return playwright.chromium.launch_persistent_context(
        profile, executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True,
        viewport={"width": 1024, "height": 700})


# Installed once in the viewer's document: after ``__lat.expect`` is set, the first input event
# starts a requestAnimationFrame watch for that text; ``shown`` is the start of the frame *after*
# the first one that contains it, i.e. the frame with the new value has been produced (the
# conservative end: it includes that frame's render and compositing). Times are epoch ms. The
# watch reads ``textContent``: ``innerText`` forced a layout of the whole page in every frame
# (median 3.6 ms flat out, up to 23 ms), the probe's own work on the page's busy main thread.
# (Before each move the bench checks that the text is nowhere in the document, hidden or not.)
_LATENCY_PROBE = """() => {
  const lat = window.__lat = {};
  const now = () => performance.timeOrigin + performance.now();
  document.addEventListener('input', () => {
    if (!lat.expect || lat.watching) return;
    lat.watching = true;
    const look = () => {
      if (document.body.textContent.includes(lat.expect)) {
        requestAnimationFrame(() => { lat.shown = now(); });
        return;
      }
      requestAnimationFrame(look);
    };
    requestAnimationFrame(look);
  }, true);
}"""


class SliderTimes(NamedTuple):
    """Per move, milliseconds: ``total`` from the keystroke to the drawn frame; ``server``
    the part between the browser's websocket sending the new value and receiving the first
    batch that shows it (the relay, the server and the way back; None where a move's messages
    were not matched)."""

    total: list[float]
    server: list[float | None]


def _shows(payload: bytes | str, text: bytes) -> bool:
    """Whether a batch from viser's websocket contains ``text``."""
    if not isinstance(payload, bytes) or len(payload) < 16:
        return False
    try:
        return text in unpack_batch(payload)
    except zstandard.ZstdError:
        return False


def _server_part(start_ms: float, text: str, sent: list[tuple[float, bytes | str]],
                 received: list[tuple[float, bytes | str]]) -> float | None:
    out = next((t for t, _ in sent if t >= start_ms), None)
    if out is None:
        return None
    wanted = text.encode()
    back = next((t for t, p in received if t >= out and _shows(p, wanted)), None)
    return None if back is None else back - out


def slider_latency(url: str, trials: int, speed: float | None = None) -> SliderTimes:
    """Milliseconds from typing a new rho into its box (a keystroke sent to Chromium) until a
    frame showing the new value has been produced, while the session plays at ``speed``; and
    the server's part of each (websocket times as Playwright reports them).

    The new value is sent on typing; it shows in the status line, which goes out in the same
    ``atomic()`` batch as the scene. Focusing and selecting the box (Playwright's actionability
    waits, which poll animation frames) happen before the clock starts; Enter, which commits
    the same value, after it stops.
    """
    from playwright.sync_api import sync_playwright

    latencies: list[float] = []
    server: list[float | None] = []
    sent: list[tuple[float, bytes | str]] = []
    received: list[tuple[float, bytes | str]] = []

    def on_websocket(socket: Any) -> None:
        socket.on("framesent", lambda p: sent.append((1000 * time.time(), p)))
        socket.on("framereceived", lambda p: received.append((1000 * time.time(), p)))

    with all_cores(), sync_playwright() as playwright, tempfile.TemporaryDirectory() as profile:
        context = _browser(playwright, profile)
        page = context.new_page()
        page.on("websocket", on_websocket)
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
            frame.evaluate("(text) => { if (document.body.textContent.includes(text)) "
                           "throw new Error(`already on the page: ${text}`); "
                           "const l = window.__lat; l.watching = false; "
                           "delete l.shown; l.expect = text; }", f"rho {rho} ·")
            sent.clear()
            received.clear()
            start = 1000 * time.time()
            page.keyboard.insert_text(str(rho))
            frame.wait_for_function("() => window.__lat.shown !== undefined", timeout=10_000)
            latencies.append(frame.evaluate("() => window.__lat.shown") - start)
            server.append(_server_part(start, f"rho {rho} \u00b7", list(sent), list(received)))
            box.press("Enter")
        context.close()
    return SliderTimes(latencies, server)


# The status line is sent in the same atomic() batch as the scene's first frame: the first
# animation frame after it is on the page is the first drawn frame. (An init script would
# miss it: on a revisit Chromium runs init scripts in the frame's about:blank document.)
_STATUS_SHOWN = "() => document.body && document.body.innerText.includes('\u00b7 episode ')"
_NEXT_FRAME = ("() => new Promise(done => requestAnimationFrame("
               "() => done(performance.timeOrigin + performance.now())))")


def _time_to_first_frame(context: Any, url: str) -> tuple[float, bool]:
    """Seconds to the first frame, and whether the viewer page came from the browser's cache
    (revalidated: ``If-None-Match``, answered ``304 Not Modified``)."""
    page = context.new_page()
    responses: list[Any] = []
    page.on("response", lambda r: responses.append(r) if r.url.endswith("/viewer/") else None)
    start = time.time()
    page.goto(url)
    frame = None
    deadline = time.monotonic() + 60
    while frame is None:
        frame = next((f for f in page.frames if "/viewer" in f.url), None)
        if time.monotonic() > deadline:
            raise RuntimeError("the landing page has no viewer frame")
        time.sleep(0.01)
    frame.wait_for_function(_STATUS_SHOWN, timeout=60_000)  # polled every animation frame
    seconds: float = frame.evaluate(_NEXT_FRAME) / 1000 - start
    # Playwright reports a revalidated page as the cached 200; the request shows it was asked
    # with the cached ETag (and the server answered 304 Not Modified)
    cached = bool(responses) and "if-none-match" in responses[0].request.all_headers()
    page.close()
    return seconds, cached


def first_frame_seconds(url: str) -> dict[str, float]:
    """Landing page to the first drawn frame: a fresh profile, then a second visit."""
    from playwright.sync_api import sync_playwright

    with all_cores(), sync_playwright() as playwright, tempfile.TemporaryDirectory() as profile:
        context = _browser(playwright, profile)
        first, _ = _time_to_first_frame(context, url)
        time.sleep(1.0)  # the first tab's session is freed
        again, cached = _time_to_first_frame(context, url)
        context.close()
    return {"web_first_frame_s": first, "web_first_frame_repeat_s": again,
            "web_first_frame_repeat_cached": float(cached)}
