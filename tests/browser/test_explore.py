"""Explore by hand in a real Chromium: dragging the robot changes the lit region without a
step, the knob turns it, a click places it or names a region, keys drive it (and not the
camera), hovering a bit chip explains the bit, freeze noise keeps the scan; on a phone-sized
screen the world fits above the panel and a tap places the robot. One server and one
browser for the module."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from playwright.sync_api import BrowserContext, FrameLocator, Page, expect

from app.web.server.in_thread import LiveApp
from app.web.session.inbox import Pause, Reset, SetConfig
from app.web.session.session import Session
from tests.support.browser import (
    Projection,
    chromium,
    drag,
    newest_session,
    open_viewer,
    screenshot,
    sessions,
    state_of,
    touch_drag,
    wait_for,
)

pytestmark = pytest.mark.browser
CENTRED = (3.0, 5.0, 0.0)  # office: the middle of the 2 m corridor, heading +x

state = state_of  # what /api/sessions says of a session


def at(module_live: LiveApp, session: Session, pose: tuple[float, float, float]) -> None:
    session.send(Pause())
    session.send(Reset(pose)).result(10)
    wait_for(lambda: state(module_live, session)["pose"][:2] == list(pose[:2]), what="the pose")


def test_dragging_the_robot_lights_another_region_without_a_step(
    module_live: LiveApp, module_tab: tuple[Page, FrameLocator, Session]
) -> None:
    page, viewer, session = module_tab
    at(module_live, session, CENTRED)
    view = module_live.context.hub.view(session.id)
    assert view is not None
    wait_for(lambda: "R2" in view.regions.lit, what="the corridor's regions")
    assert "R9" not in view.regions.lit
    steps = state(module_live, session)["total_steps"]
    screenshot(page, "explore-before-drag")
    where = Projection(page, module_live, session.id)
    drag(page, where.page_point(3.0, 5.0), where.page_point(3.4, 4.55))
    x, y, theta = wait_for(lambda: state(module_live, session)["pose"][1] < 4.7 and
                           state(module_live, session)["pose"], what="the dragged pose")
    assert (x, y) == pytest.approx((3.4, 4.55), abs=0.08) and theta == pytest.approx(0.0)
    wait_for(lambda: "R9" in view.regions.lit, what="R9 lit next to the wall")
    expect(viewer.locator('[data-bit="6"][data-on="1"]')).to_be_visible()
    assert state(module_live, session)["total_steps"] == steps  # no step was taken
    page.wait_for_timeout(600)
    screenshot(page, "explore-after-drag")


def test_the_knob_turns_the_robot(
    module_live: LiveApp, module_tab: tuple[Page, FrameLocator, Session]
) -> None:
    page, _, session = module_tab
    at(module_live, session, CENTRED)
    where = Projection(page, module_live, session.id)
    drag(page, where.page_point(3.55, 5.0), where.page_point(3.0, 6.0), moves=10)
    theta = wait_for(lambda: abs(state(module_live, session)["pose"][2]) > 0.5 and
                     state(module_live, session)["pose"][2], what="a new heading")
    assert theta == pytest.approx(math.pi / 2, abs=0.15)
    assert state(module_live, session)["pose"][:2] == pytest.approx(CENTRED[:2])


def test_a_click_places_the_robot_or_names_a_region(
    module_live: LiveApp, module_tab: tuple[Page, FrameLocator, Session]
) -> None:
    page, viewer, session = module_tab
    at(module_live, session, CENTRED)
    where = Projection(page, module_live, session.id)
    page.mouse.click(*where.page_point(4.0, 5.0))  # 1 m ahead: in R4
    expect(viewer.get_by_text("R4 (front, ring region)")).to_be_visible()
    assert state(module_live, session)["pose"][:2] == list(CENTRED[:2])
    page.mouse.click(*where.page_point(10.0, 5.0))  # far along the corridor: the floor
    wait_for(lambda: state(module_live, session)["pose"][0] > 9.5, what="the robot placed there")
    assert state(module_live, session)["pose"][:2] == pytest.approx((10.0, 5.0), abs=0.08)
    page.mouse.click(*where.page_point(4.0, 8.0))  # inside the wall block: not placed
    page.wait_for_timeout(800)
    assert state(module_live, session)["pose"][0] > 9.5


def test_keys_drive_the_robot_and_not_the_camera(
    module_live: LiveApp, module_tab: tuple[Page, FrameLocator, Session]
) -> None:
    page, _, session = module_tab
    at(module_live, session, CENTRED)
    camera = module_live.context.viser_server.get_clients()[int(session.id[4:])].camera
    before_camera = np.array(camera.position)
    steps = state(module_live, session)["total_steps"]
    page.locator("header h1").click()  # focus on the page, not on a widget
    for key in ("w", "ArrowUp", "a", "d", "ArrowLeft"):
        page.keyboard.press(key)
        page.wait_for_timeout(250)  # a person's pace; the page spaces presses by 120 ms
    wait_for(lambda: state(module_live, session)["total_steps"] == steps + 5, what="five steps")
    after = state(module_live, session)
    assert after["pose"][0] > CENTRED[0] + 0.3  # it drove east
    last = session.call(lambda learner: learner.last).result(10)
    assert last.action == 1 and last.td_error == 0.0  # left, and a hand step learns nothing
    page.keyboard.press("q")  # turn on the spot: no step
    wait_for(lambda: state(module_live, session)["pose"][2] != after["pose"][2], what="a turn")
    assert state(module_live, session)["total_steps"] == steps + 5
    page.wait_for_timeout(300)
    np.testing.assert_allclose(np.array(camera.position), before_camera)


def test_hovering_a_bit_chip_explains_it(
    module_live: LiveApp, module_tab: tuple[Page, FrameLocator, Session]
) -> None:
    page, viewer, session = module_tab
    at(module_live, session, (3.0, 4.5, 0.0))  # next to the right wall: tau(R9) on
    panel = module_live.context.hub.panel(session.id)
    assert panel is not None
    explore = panel.explore
    viewer.locator('[data-bit="6"]').hover()
    wait_for(lambda: explore.highlight.regions == ("R9",), what="R9 outlined")
    wait_for(lambda: explore.highlight.pieces >= 1, what="the piece that sets it")
    expect(viewer.get_by_text("bit 6: tau(R9) = 1")).to_be_visible()
    page.wait_for_timeout(600)
    screenshot(page, "explore-bit-6")
    viewer.locator('[data-bit="1"]').hover()  # tau'(R2): R3 -> R2
    wait_for(lambda: explore.highlight.regions == ("R3", "R2"), what="R3 and R2 outlined")
    page.locator("header h1").hover()  # leaving the chips
    wait_for(lambda: explore.selection is None, what="the explanation off again")


def test_freeze_noise_keeps_the_scan_while_the_robot_is_moved(
    module_live: LiveApp, module_tab: tuple[Page, FrameLocator, Session]
) -> None:
    page, viewer, session = module_tab
    session.send(SetConfig(session.config.model_copy(update={"rho": 20}))).result(10)
    at(module_live, session, CENTRED)

    def pieces() -> np.ndarray:
        return session.call(lambda learner: learner.observation().lines_world).result(10)

    def turn_on_the_spot() -> None:
        heading = state(module_live, session)["pose"][2]
        page.locator("header h1").click()
        page.keyboard.press("e")
        wait_for(lambda: state(module_live, session)["pose"][2] != heading, what="a turn")

    viewer.get_by_role("checkbox", name="Freeze noise").check()
    wait_for(lambda: session.call(lambda learner: learner.agent.noise_frozen).result(10),
             what="the noise frozen")
    frozen = pieces()
    turn_on_the_spot()  # from the same place the same holes, pieces, jitter
    np.testing.assert_array_equal(pieces(), frozen)
    viewer.get_by_role("checkbox", name="Freeze noise").uncheck()
    wait_for(lambda: not session.call(lambda learner: learner.agent.noise_frozen).result(10),
             what="the noise free again")
    turn_on_the_spot()  # fresh noise: other holes
    now = pieces()
    assert now.shape != frozen.shape or not np.allclose(now, frozen)
    session.send(SetConfig(session.config.model_copy(update={"rho": None}))).result(10)


def test_the_camera_is_fitted_again_when_the_window_changes_size(
    module_live: LiveApp, module_tab: tuple[Page, FrameLocator, Session]
) -> None:
    page, _, session = module_tab
    canvas = module_live.context.hub.canvas(int(session.id[4:]))
    assert canvas is not None and canvas.fits >= 1
    fits = canvas.fits
    page.set_viewport_size({"width": 1280, "height": 560})
    wait_for(lambda: canvas.fits > fits, what="a new fit")
    page.wait_for_timeout(800)
    where = Projection(page, module_live, session.id)
    for corner in ((0.0, 0.0), (14.0, 0.0), (0.0, 10.0), (14.0, 10.0)):
        assert where.inside(*corner), corner
    screenshot(page, "explore-resized")
    page.set_viewport_size({"width": 1024, "height": 700})


@pytest.fixture(scope="module")
def phone(module_browser: BrowserContext) -> Iterator[BrowserContext]:
    module_browser.close()  # one page drawing at a time: SwiftShader takes both cores
    with chromium(viewport={"width": 390, "height": 844}, has_touch=True,
                  is_mobile=True) as context:
        yield context


def test_on_a_phone_the_world_fits_above_the_panel_and_a_tap_places_the_robot(
    module_live: LiveApp, phone: BrowserContext
) -> None:
    known = {s["id"] for s in sessions(module_live)}
    page, viewer = open_viewer(phone, module_live)
    # the panel's sheet spans the phone's width (viser makes it a 20em card at the right)
    sheet = viewer.locator('.mantine-Paper-root[style*="position: fixed"]').first.bounding_box()
    assert sheet is not None and sheet["width"] >= 0.97 * 390, sheet
    session = newest_session(module_live, known)
    canvas = wait_for(lambda: module_live.context.hub.canvas(int(session.id[4:])),
                      what="the canvas fit")
    wait_for(lambda: canvas.fits >= 1 and canvas.size is not None and
             canvas.size[0] < canvas.size[1], what="a portrait canvas fitted")
    at(module_live, session, CENTRED)
    corners = ((0.0, 0.0), (14.0, 0.0), (0.0, 10.0), (14.0, 10.0))
    # the camera's fit reaches the page after a frame or two (seconds on a loaded machine):
    # wait until the whole world is in view, then check where
    def in_view() -> Projection | None:
        projection = Projection(page, module_live, session.id)
        return projection if all(projection.inside(*c) for c in corners) else None

    where = wait_for(in_view, timeout=20, what="the whole world in view")
    for corner in corners:
        assert where.inside(*corner), corner
        # ... and in the upper part, above the panel's sheet
        assert where.page_point(*corner)[1] < where.rect[1] + 0.45 * where.rect[3], corner
    screenshot(page, "explore-phone")
    touch_drag(page, where.page_point(3.0, 5.0), where.page_point(3.4, 4.6))
    wait_for(lambda: state(module_live, session)["pose"][1] < 4.75,
             what="the robot dragged by touch")
    x, y, _ = state(module_live, session)["pose"]
    touch_drag(page, where.page_point(x + 0.55, y), where.page_point(x, y + 1.0), moves=8)
    wait_for(lambda: state(module_live, session)["pose"][2] > 1.0, what="turned by the knob")
    page.touchscreen.tap(*where.page_point(10.0, 5.0))
    wait_for(lambda: state(module_live, session)["pose"][0] > 9.5, what="the robot placed by a tap")
    page.wait_for_timeout(800)
    screenshot(page, "explore-phone-tapped")
    page.close()
