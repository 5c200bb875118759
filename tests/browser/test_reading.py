"""The panel's Reading dropdown in a real Chromium: picking another reading restarts the
tab's learner under it (the panel says so, REST reports it), keeps world and noise, and the
near regions drawn and lit are the new reading's. Only one reading ships today, so the test
adds a second one (``test-deep``: other near-region depth and step length) to READINGS before
the server starts, in this process."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import BrowserContext, FrameLocator, Page, expect

from app.web import WebSettings
from app.web.server.in_thread import LiveApp
from app.web.session.inbox import Reset
from rlpr import readings
from rlpr.readings import DEFAULT_READING, get_reading
from tests.support.browser import newest_session, open_viewer, state_of, wait_for

pytestmark = pytest.mark.browser
OTHER = "test-deep"


@pytest.fixture
def other(monkeypatch: pytest.MonkeyPatch) -> str:
    base = get_reading(DEFAULT_READING)
    monkeypatch.setitem(readings.READINGS, OTHER, base.model_copy(update={
        "near_depth": 0.75 if base.near_depth < 0.7 else 0.4,
        "forward_step": 0.2 if base.forward_step != 0.2 else 0.15}))
    return OTHER


@pytest.fixture
def web_settings(other: str, tmp_path: Path) -> WebSettings:
    return WebSettings(port=0, max_jobs=1, data_dir=tmp_path / "data")


def row_input(viewer: FrameLocator, label: str) -> Any:
    """The input of a viser control, found from its label (viser-facts.md)."""
    row = viewer.get_by_text(label, exact=True).locator(
        "xpath=ancestor::*[contains(@class, 'Flex-root')][1]")
    return row.locator("input:not([type=hidden])").last


def pick_reading(page: Page, viewer: FrameLocator, name: str) -> None:
    row_input(viewer, "Reading").click()
    viewer.get_by_role("option", name=name, exact=True).click()


def test_picking_another_reading_restarts_the_learner_under_it(
    other: str, live_app: LiveApp, browser: BrowserContext,
    screenshot: Callable[[Page, str], Path],
) -> None:
    page, viewer = open_viewer(browser, live_app)
    session = newest_session(live_app)
    view = live_app.context.hub.view(session.id)
    assert view is not None
    default, deep = get_reading(DEFAULT_READING), get_reading(other)
    assert state_of(live_app, session)["reading"] == DEFAULT_READING
    expect(row_input(viewer, "Reading")).to_have_value(DEFAULT_READING)

    rho = row_input(viewer, "rho (holes)")  # noise of the person's own: kept by the switch
    rho.fill("6")
    rho.press("Enter")
    wait_for(lambda: state_of(live_app, session)["sim"]["rho"] == 6, what="rho = 6")
    session.send(Reset()).result(10)
    session.call(lambda learner: None).result(10)

    row_input(viewer, "Reading").click()
    expect(viewer.get_by_role("option", name=other, exact=True)).to_be_visible()
    screenshot(page, "dropdown-open")
    viewer.get_by_role("option", name=other, exact=True).click()
    state = wait_for(lambda: (s := state_of(live_app, session))["reading"] == other and s,
                     what="the session under the other reading")
    assert state["reading_note"] == f"reading changed to {other}: learning restarted"
    assert state["policy"] == f"new learner (reading {other})"
    assert state["near_depth"] == deep.near_depth
    assert state["sim"] == deep.sim(rho=6).model_dump(mode="json")
    assert state["world"] == "office"
    expect(viewer.get_by_text(f"Reading changed to {other}: learning restarted.").first
           ).to_be_visible()
    expect(row_input(viewer, "Reading")).to_have_value(other)
    expect(viewer.get_by_text(f"near regions {deep.near_depth:g} m deep").first).to_be_visible()
    wait_for(lambda: view.regions.config.near_depth == deep.near_depth,
             what="the near regions drawn at the new depth")

    # a wall to the right, beyond the shallower near region and inside the deeper one
    shallow, deeper = sorted((default.near_depth, deep.near_depth))
    beyond = (shallow + deeper) / 2
    pose = (3.0, 4.0 + state["sim"]["robot_radius"] + beyond, 0.0)  # office: wall y = 4
    session.send(Reset(pose)).result(10)
    lit_in_deep = deep.near_depth == deeper
    wait_for(lambda: ("R9" in view.regions.lit) is lit_in_deep, what="R9 as the reading says")
    page.wait_for_timeout(800)
    screenshot(page, "other-reading")

    pick_reading(page, viewer, DEFAULT_READING)
    back = wait_for(lambda: (s := state_of(live_app, session))["reading"] == DEFAULT_READING
                    and s, what="back to the default reading")
    assert back["sim"] == default.sim(rho=6).model_dump(mode="json")
    expect(viewer.get_by_text(f"Reading changed to {DEFAULT_READING}: learning restarted."
                              ).first).to_be_visible()
    session.send(Reset(pose)).result(10)
    wait_for(lambda: view.regions.config.near_depth == default.near_depth
             and ("R9" in view.regions.lit) is not lit_in_deep, what="R9 as the default says")
