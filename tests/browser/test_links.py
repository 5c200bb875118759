"""Links in a real Chromium: a lesson's step opened from a slide's link, "Copy link" giving a
link that opens the same scene in a fresh tab, and a bad or stale link saying why on the page
while the tab stays as it was. One server and one browser for the module."""

from __future__ import annotations

import math
import re

import pytest
from playwright.sync_api import BrowserContext, Page, expect

from app.web.server.in_thread import LiveApp
from app.web.session.session import Session
from tests.support.browser import open_viewer, screenshot, state_of, wait_for

pytestmark = pytest.mark.browser

SCENE = "?world=loop&rho=10&prolong=0.05&sigma=0.9&policy=office-grlpr&pose=1.5,3,90&bit=6&" \
        "views=regions,traces"


def open_tab(browser: BrowserContext, live: LiveApp, path: str) -> tuple[Page, Session]:
    before = {s.id for s in live.context.hub.sessions()}
    page, _ = open_viewer(browser, live, path)
    session = wait_for(lambda: next((s for s in live.context.hub.sessions()
                                     if s.id not in before), None), what="the tab's session")
    return page, session  # type: ignore[return-value]


def scene_of(live: LiveApp, session: Session) -> dict[str, object]:
    state = state_of(live, session)
    teaching = live.context.hub.panel(session.id).teaching  # type: ignore[union-attr]
    return {"world": state["world"], "rho": state["sim"]["rho"],
            "prolongation": state["sim"]["prolongation"], "sigma": state["sim"]["sigma"],
            "policy": teaching.shown_policy(session.state), "learning": state["learning"],
            "pose": tuple(round(v, 3) for v in state["pose"]), "views": teaching.views(),
            "bit": teaching.explain_bit(), "lesson": teaching.running}


def test_a_slide_links_to_a_lesson_s_third_step(module_browser: BrowserContext,
                                                module_live: LiveApp) -> None:
    page, session = open_tab(module_browser, module_live, "?lesson=1-regions&step=3")
    viewer = page.frame_locator("#viewer")
    expect(viewer.get_by_text("step 3 of 5")).to_be_visible(timeout=30_000)
    expect(viewer.get_by_text("Link opened:", exact=True)).to_be_visible()
    teaching = module_live.context.hub.panel(session.id).teaching  # type: ignore[union-attr]
    assert teaching.running == ("1-regions", 2)
    page.close()


def test_copy_link_opens_the_same_scene_in_a_fresh_tab(module_browser: BrowserContext,
                                                       module_live: LiveApp) -> None:
    module_browser.grant_permissions(["clipboard-read", "clipboard-write"])
    page, session = open_tab(module_browser, module_live, SCENE)
    viewer = page.frame_locator("#viewer")
    expect(viewer.get_by_text("Link opened:", exact=True)).to_be_visible(timeout=30_000)
    shown = wait_for(lambda: (s := scene_of(module_live, session))["world"] == "loop" and s,
                     what="the linked scene")
    assert shown["rho"] == 10 and shown["prolongation"] == 0.05 and shown["sigma"] == 0.9
    assert shown["policy"] == "office-grlpr" and shown["bit"] == 6
    assert shown["pose"][:2] == (1.5, 3.0) and math.isclose(  # type: ignore[index]
        shown["pose"][2], math.pi / 2, abs_tol=1e-3)  # type: ignore[index]
    page.locator("#copy-link").click()
    note = page.locator("#link-note")
    expect(note).to_contain_text(re.compile(r"Link (copied|this link)"), timeout=10_000)
    url = re.search(r"http://\S+", note.inner_text())
    assert url is not None
    copied = page.evaluate("navigator.clipboard.readText()")
    assert copied == url.group(0)
    screenshot(page, "link-copied")
    fresh, other = open_tab(module_browser, module_live, url.group(0).removeprefix(
        module_live.url.rstrip("/")).lstrip("/"))
    expect(fresh.frame_locator("#viewer").get_by_text("Link opened:", exact=True)).to_be_visible(
        timeout=30_000)
    again = wait_for(lambda: (s := scene_of(module_live, other))["world"] == "loop" and s,
                     what="the copied scene in the fresh tab")
    assert other.id != session.id
    assert again == shown
    screenshot(fresh, "link-opened")
    fresh.close()
    page.close()


@pytest.mark.parametrize(("link", "said"), [
    ("?world=ofice&pose=1,2", ["world 'ofice': not on this server (did you mean 'office'?)",
                               "pose: expected x,y,heading"]),
    ("?world=office&pose=7,0.1,0", ["pose (7, 0.1): not a place in 'office' where the robot "
                                    "fits"]),
])
def test_a_bad_or_stale_link_says_why_and_changes_nothing(
        module_browser: BrowserContext, module_live: LiveApp, link: str, said: list[str]
) -> None:
    page, session = open_tab(module_browser, module_live, link)
    note = page.locator(".note")
    expect(note).to_contain_text("Link not opened:", timeout=30_000)
    for text in said:
        expect(note).to_contain_text(text)
    state = state_of(module_live, session)
    assert state["world"] == module_live.context.world.name  # the tab as a new tab starts
    assert page.frame_locator("#viewer").get_by_role("button", name="Step", exact=True).is_visible()
    screenshot(page, "link-bad")
    page.close()


def test_the_header_copies_nothing_before_the_panel_is_there(
        module_browser: BrowserContext, module_live: LiveApp) -> None:
    page = module_browser.new_page()
    page.route("**/viewer/**", lambda route: route.abort())
    page.goto(module_live.url)
    page.locator("#copy-link").click()
    expect(page.locator(".note")).to_contain_text("has not drawn its panel yet")
    page.close()
