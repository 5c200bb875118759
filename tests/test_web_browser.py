"""The visualiser in a real Chromium: the page loads, the viewer connects, Step moves the robot."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import pytest
from playwright.sync_api import BrowserContext, FrameLocator, Page, expect

from app.web import WebSettings
from app.web.live import LiveApp

pytestmark = pytest.mark.browser
CONNECT_TIMEOUT_MS = 60_000


def sessions(live: LiveApp) -> list[dict[str, Any]]:
    response = httpx.get(f"{live.url}api/sessions", timeout=10)
    response.raise_for_status()
    result: list[dict[str, Any]] = response.json()
    return result


def wait_for(condition: Callable[[], Any], timeout: float = 20.0, what: str = "") -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what or condition}")


def open_viewer(browser: BrowserContext, live: LiveApp) -> tuple[Page, FrameLocator]:
    page = browser.new_page()
    page.goto(live.url)
    expect(page.locator("header h1")).to_have_text("RLPR Lab")
    viewer = page.frame_locator("#viewer")
    expect(viewer.get_by_role("button", name="Step")).to_be_visible(timeout=CONNECT_TIMEOUT_MS)
    notice = viewer.locator(".mantine-Notification-root", has_text="Software WebGL")
    if notice.count():  # SwiftShader's notice covers the top-left corner of the scene
        notice.locator("button").click()
        expect(notice).to_have_count(0)
    return page, viewer


def test_landing_page_connects_the_viewer(
    live_app: LiveApp, browser: BrowserContext, screenshot: Callable[[Page, str], Path]
) -> None:
    page, viewer = open_viewer(browser, live_app)
    expect(page.locator("#status")).to_contain_text("world office")
    (session,) = wait_for(lambda: [s for s in sessions(live_app) if s["frames"] > 0],
                          what="a session that has sent a frame")
    assert session["id"].startswith("tab-")
    expect(viewer.get_by_text(f"episode {session['episode']}").first).to_be_visible()
    page.wait_for_timeout(1500)  # let SwiftShader draw the scene
    screenshot(page, "connected")


def test_step_moves_the_robot(
    live_app: LiveApp, browser: BrowserContext, screenshot: Callable[[Page, str], Path]
) -> None:
    page, viewer = open_viewer(browser, live_app)
    (before,) = wait_for(lambda: sessions(live_app), what="the tab's session")
    assert before["steps"] == 0
    screenshot(page, "before")
    for _ in range(5):
        viewer.get_by_role("button", name="Step").click()
    (after,) = wait_for(lambda: [s for s in sessions(live_app) if s["total_steps"] >= 5],
                        what="five steps")
    assert after["id"] == before["id"]
    assert after["pose"][:2] != before["pose"][:2]
    expect(viewer.get_by_text("step 5").first).to_be_visible()
    page.wait_for_timeout(800)
    screenshot(page, "after-5-steps")


def test_play_and_pause(
    live_app: LiveApp, browser: BrowserContext, screenshot: Callable[[Page, str], Path]
) -> None:
    page, viewer = open_viewer(browser, live_app)
    viewer.get_by_role("button", name="Play").click()
    wait_for(lambda: sessions(live_app)[0]["total_steps"] >= 10, what="ten steps while playing")
    viewer.get_by_role("button", name="Pause").click()
    paused = wait_for(lambda: [s for s in sessions(live_app) if not s["playing"]], what="pause")
    time.sleep(0.5)
    assert sessions(live_app)[0]["total_steps"] == paused[0]["total_steps"]
    screenshot(page, "paused")


def test_closing_the_tab_frees_its_session(live_app: LiveApp, browser: BrowserContext) -> None:
    page, _ = open_viewer(browser, live_app)
    wait_for(lambda: len(sessions(live_app)) == 1, what="one session")
    page.close()
    wait_for(lambda: sessions(live_app) == [], what="the session to be freed")


def test_speed_slider_sets_the_session_speed(
    live_app: LiveApp, browser: BrowserContext, screenshot: Callable[[Page, str], Path]
) -> None:
    page, viewer = open_viewer(browser, live_app)
    row = viewer.get_by_text("Speed (steps/s)").locator(
        "xpath=ancestor::*[contains(@class, 'Flex-root')][1]"
    )
    number = row.locator("input").last
    number.fill("10")  # the last slider position: as fast as possible
    number.press("Enter")
    wait_for(lambda: sessions(live_app)[0]["steps_per_second"] is None, what="speed = max")
    expect(viewer.get_by_text("as fast as possible").first).to_be_visible()
    screenshot(page, "max-speed")


def test_rest_commands_show_in_the_viewer(
    live_app: LiveApp, browser: BrowserContext, screenshot: Callable[[Page, str], Path]
) -> None:
    page, viewer = open_viewer(browser, live_app)
    (session,) = wait_for(lambda: sessions(live_app), what="the tab's session")
    response = httpx.post(
        f"{live_app.url}api/sessions/{session['id']}/commands",
        json={"command": "step", "count": 3}, timeout=10,
    )
    assert response.json()["total_steps"] == 3
    expect(viewer.get_by_text("step 3").first).to_be_visible()
    screenshot(page, "three-rest-steps")


@pytest.mark.parametrize(
    "web_settings",
    [WebSettings(port=0, shared=True, presenter_token="tok3n", max_jobs=1)],
)
def test_shared_mode_has_one_presenter(
    live_app: LiveApp, browser: BrowserContext, screenshot: Callable[[Page, str], Path]
) -> None:
    presenter, presenter_view = open_viewer(browser, live_app)
    viewer_page = browser.new_page()
    viewer_page.goto(live_app.url)
    audience = viewer_page.frame_locator("#viewer")
    take_over = audience.get_by_role("button", name="Become presenter")
    expect(take_over).to_be_visible(timeout=CONNECT_TIMEOUT_MS)
    expect(audience.get_by_role("button", name="Step")).to_have_count(0)
    assert [s["id"] for s in sessions(live_app)] == ["shared"]

    presenter_view.get_by_role("button", name="Step").click()
    wait_for(lambda: sessions(live_app)[0]["total_steps"] == 1, what="the presenter's step")
    expect(audience.get_by_text("step 1").first).to_be_visible()  # everyone sees it
    screenshot(viewer_page, "audience")

    row = audience.get_by_text("Presenter token").locator(
        "xpath=ancestor::*[contains(@class, 'Flex-root')][1]"
    )
    row.locator("input").fill("tok3n")
    take_over.click()
    expect(audience.get_by_role("button", name="Step")).to_be_visible()
    expect(presenter_view.get_by_role("button", name="Become presenter")).to_be_visible()
    expect(presenter_view.get_by_role("button", name="Step")).to_have_count(0)
    screenshot(presenter, "demoted")
