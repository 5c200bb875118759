"""A classroom on one server, in a real Chromium (issue 13): a tab served by a worker process
of ``--workers 2``, the panel's note when the frame rate is reduced, the time to the first
frame and the cached viewer page on a second visit."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from playwright.sync_api import BrowserContext, Page, expect

from app.web import WebSettings
from app.web.server.in_thread import LiveApp, serve_in_thread
from bench.browser import first_frame_seconds
from tests.support.browser import in_own_thread, sessions, wait_for
from tests.support.browser import open_landing as open_viewer

pytestmark = pytest.mark.browser


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[LiveApp]:
    with serve_in_thread(WebSettings(port=0, workers=2, max_jobs=1,
                                     data_dir=tmp_path / "data")) as live:
        yield live


def test_a_tab_is_served_by_a_worker_process(
        cluster: LiveApp, browser: BrowserContext,
        screenshot: Callable[[Page, str], Path]) -> None:
    page, viewer = open_viewer(browser, cluster)
    (state,) = wait_for(lambda: sessions(cluster), what="the tab's session")
    assert state["id"].startswith("tab-0-")  # the first tab goes to worker 0
    for _ in range(5):
        viewer.get_by_role("button", name="Step").click()
    wait_for(lambda: sessions(cluster)[0]["total_steps"] >= 5, what="five steps")
    expect(viewer.get_by_text("step 5 ·", exact=False)).to_be_visible(timeout=20_000)
    screenshot(page, "stepped")
    page.close()
    wait_for(lambda: not sessions(cluster), what="the worker freeing the session")


def test_a_tab_whose_worker_dies_reconnects_and_steps_again(
        cluster: LiveApp, browser: BrowserContext,
        screenshot: Callable[[Page, str], Path]) -> None:
    """The front starts a killed worker again; viser's page reconnects by itself and the tab
    gets a new session, on the worker with the fewest tabs, that answers the panel."""
    page, viewer = open_viewer(browser, cluster)
    (state,) = wait_for(lambda: sessions(cluster), what="the tab's session")
    assert state["id"].startswith("tab-0-")
    pool = cluster.context.hub._pool  # type: ignore[attr-defined]
    pool.workers[0].process.kill()
    (state,) = wait_for(lambda: [s for s in sessions(cluster) if s["id"] != state["id"]] or None,
                        timeout=60, what="the tab's new session after the worker died")
    assert state["id"].startswith(("tab-1-", "tab-0-r1-")), state["id"]
    viewer.get_by_role("button", name="Step").click()
    wait_for(lambda: sessions(cluster)[0]["total_steps"] >= 1, what="a step in the new session")
    expect(viewer.get_by_text("step 1 ·", exact=False)).to_be_visible(timeout=20_000)
    screenshot(page, "reconnected")
    wait_for(lambda: pool.running == 2, timeout=60, what="worker 0 serving again")
    page.close()


def test_the_panel_says_when_the_frame_rate_is_reduced(
        live_app: LiveApp, browser: BrowserContext,
        screenshot: Callable[[Page, str], Path]) -> None:
    page, viewer = open_viewer(browser, live_app)
    wait_for(lambda: sessions(live_app), what="the tab's session")
    note = viewer.get_by_text("Reduced frame rate", exact=False)
    expect(note).to_have_count(0)
    clock = live_app.context.hub.clock  # type: ignore[attr-defined]
    clock._adaptive, clock._rate = False, 8.0  # as when the server cannot keep up
    viewer.get_by_role("button", name="Play").click()
    expect(note).to_be_visible(timeout=20_000)
    expect(viewer.get_by_text("about 8 frames/s", exact=False)).to_be_visible()
    assert sessions(live_app)[0]["frame_rate"] == 8.0
    screenshot(page, "reduced")
    clock._rate = clock.max_rate
    expect(note).to_have_count(0, timeout=20_000)


def test_the_first_frame_is_timed_and_the_second_visit_is_cached(live_app: LiveApp) -> None:
    # what rlpr-lab bench reports as web_first_frame_s (landing page to the first drawn frame)
    figures = in_own_thread(first_frame_seconds, live_app.url)  # it starts a Playwright
    assert 0 < figures["web_first_frame_s"] < 60, figures
    assert 0 < figures["web_first_frame_repeat_s"] < 60, figures
    assert figures["web_first_frame_repeat_cached"] == 1.0  # /viewer/ was a 304 the 2nd time
