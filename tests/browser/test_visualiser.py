"""The visualiser in a real Chromium: the page loads and connects, Step moves the robot, the
rho slider changes the noise and the drawing, the right RLPR region lights up next to a wall,
background training draws the learning curve, transfer shows Conf(pi') and drives."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from playwright.sync_api import BrowserContext, FrameLocator, Page, expect

from app.web import WebSettings
from app.web.panel.view import ANSWER_ATTRIBUTE
from app.web.server.in_thread import LiveApp
from app.web.session.inbox import Pause, Play, Reset, SetSpeed, Step
from app.web.session.session import Session
from tests.support.browser import in_own_thread, sessions, wait_for
from tests.support.browser import open_landing as open_viewer

pytestmark = pytest.mark.browser
CONNECT_TIMEOUT_MS = 60_000


def the_session(live: LiveApp) -> Session:
    (state,) = wait_for(lambda: sessions(live), what="the tab's session")
    session = live.context.hub.get(state["id"])
    assert session is not None
    return session


def slider_input(viewer: FrameLocator, label: str) -> Any:
    """The number box of a viser slider (see shared/notes/viser-facts.md)."""
    row = viewer.get_by_text(label, exact=True).locator(
        "xpath=ancestor::*[contains(@class, 'Flex-root')][1]"
    )
    return row.locator("input").last


def test_landing_page_connects_the_viewer(
    live_app: LiveApp, browser: BrowserContext, screenshot: Callable[[Page, str], Path]
) -> None:
    page, viewer = open_viewer(browser, live_app)
    # the server's world, not the tab's: a demo may drive in another (issue 30)
    expect(page.locator("#status")).to_contain_text("new tabs start in office")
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
    number = slider_input(viewer, "Speed (steps/s)")
    expect(number).to_have_value("10")  # the box shows steps/s, not a slider position
    number.fill("40")
    number.press("Enter")
    wait_for(lambda: sessions(live_app)[0]["steps_per_second"] == 40, what="speed = 40")
    expect(viewer.get_by_text("40 steps/s").first).to_be_visible()
    viewer.get_by_role("checkbox", name="As fast as possible").check()
    wait_for(lambda: sessions(live_app)[0]["steps_per_second"] is None, what="speed = max")
    expect(viewer.get_by_text("as fast as possible").first).to_be_visible()
    number.fill("25")  # moving the slider again leaves "as fast as possible"
    number.press("Enter")
    wait_for(lambda: sessions(live_app)[0]["steps_per_second"] == 25, what="speed = 25")
    expect(viewer.get_by_role("checkbox", name="As fast as possible")).not_to_be_checked()
    screenshot(page, "speed")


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


NEXT_TO_WALL = (3.0, 4.5, 0.0)  # office: heading +x, the wall y = 4 0.5 m to the right


def test_rho_slider_changes_the_noise_and_the_drawing(
    live_app: LiveApp, browser: BrowserContext, screenshot: Callable[[Page, str], Path]
) -> None:
    page, viewer = open_viewer(browser, live_app)
    session = the_session(live_app)
    view = live_app.context.hub.view(session.id)
    assert view is not None
    assert sessions(live_app)[0]["sim"]["rho"] is None  # perfect lines to begin with
    session.send(Reset(NEXT_TO_WALL)).result(10)
    clean = wait_for(lambda: view.perception.drawn_pieces, what="pieces drawn")
    page.wait_for_timeout(800)
    screenshot(page, "perfect-lines")

    number = slider_input(viewer, "rho (holes)")
    number.fill("30")
    number.press("Enter")
    wait_for(lambda: sessions(live_app)[0]["sim"]["rho"] == 30, what="rho = 30 in the session")
    expect(viewer.get_by_role("checkbox", name="Perfect lines")).not_to_be_checked()
    session.send(Reset(NEXT_TO_WALL)).result(10)  # same pose, noisy detection now
    noisy = wait_for(lambda: view.perception.drawn_pieces > clean and view.perception.drawn_pieces,
                     what="more pieces drawn")
    assert sessions(live_app)[0]["detected_lines"] == noisy
    expect(viewer.get_by_text(f"{noisy} detected pieces").first).to_be_visible()
    page.wait_for_timeout(800)
    screenshot(page, "rho-30")


def test_the_near_right_region_lights_up_next_to_a_wall(
    live_app: LiveApp, browser: BrowserContext, screenshot: Callable[[Page, str], Path]
) -> None:
    page, viewer = open_viewer(browser, live_app)
    session = the_session(live_app)
    view = live_app.context.hub.view(session.id)
    assert view is not None
    session.send(Reset(NEXT_TO_WALL)).result(10)
    wait_for(lambda: sessions(live_app)[0]["pose"][:2] == [3.0, 4.5], what="the pose")
    wait_for(lambda: "R9" in view.regions.lit, what="R9 (near right) lit")
    assert view.regions.lit >= {"R9", "R10"}
    assert not view.regions.lit & {"R11", "R12", "R13"}  # nothing near in front or left
    # eq1: bit 6 = tau(R9), bit 10 = tau(R13)
    expect(viewer.locator('[data-bit="6"][data-on="1"]')).to_be_visible()
    expect(viewer.locator('[data-bit="10"][data-on="0"]')).to_be_visible()
    page.wait_for_timeout(1000)
    screenshot(page, "next-to-wall")


def test_training_in_the_background_draws_the_curve(
    live_app: LiveApp, browser: BrowserContext, screenshot: Callable[[Page, str], Path]
) -> None:
    page, viewer = open_viewer(browser, live_app)
    session = the_session(live_app)
    controller = live_app.context.hub.controller(session.id)
    assert controller is not None
    episodes = viewer.get_by_text("Episodes", exact=True).locator(
        "xpath=ancestor::*[contains(@class, 'Flex-root')][1]").locator("input").last
    episodes.fill("200")
    episodes.press("Enter")
    viewer.get_by_role("button", name="Train in background").click()
    wait_for(lambda: len(controller.curve) == 2, timeout=90, what="two test blocks")
    expect(viewer.get_by_text("200 episodes: success").first).to_be_visible(timeout=20_000)
    wait_for(lambda: sessions(live_app)[0]["policy"].startswith("trained"), what="adopted")
    assert [p.episode for p in controller.curve] == [100, 200]
    assert sessions(live_app)[0]["observations"] > 0
    viewer.get_by_text("test blocks (greedy, fixed starts)").scroll_into_view_if_needed()
    page.wait_for_timeout(1500)
    screenshot(page, "curve")


@pytest.mark.slow(seconds=20)
def test_transfer_shows_conf_and_drives_in_the_target_world(
    live_app: LiveApp, browser: BrowserContext, screenshot: Callable[[Page, str], Path]
) -> None:
    page, viewer = open_viewer(browser, live_app)
    session = the_session(live_app)
    session.send(Step(1500)).result(30)  # something learned, in learn mode
    viewer.get_by_role("button", name="Transfer and drive").click()
    conf = viewer.get_by_text("Conf(π') =").first
    expect(conf).to_be_visible(timeout=30_000)
    state = wait_for(lambda: [s for s in sessions(live_app) if s["world"] != "office"],
                     what="the target world")[0]
    assert not state["learning"]
    assert state["policy_kind"] == "rlpr-only"
    wait_for(lambda: sessions(live_app)[0]["total_steps"] > 1510, what="driving there")
    conf.scroll_into_view_if_needed()
    page.wait_for_timeout(1500)
    screenshot(page, "transferred")


def test_the_latency_probe_times_a_typed_rho_until_the_page_shows_it(live_app: LiveApp) -> None:
    # rlpr-lab bench's slider figure: the probe waits until each typed value is on the page
    # (and fails after 10 s otherwise); each move takes a positive, plausible time.
    from bench.browser import slider_latency

    times = in_own_thread(slider_latency, live_app.url, trials=3)  # it starts a Playwright
    assert len(times.total) == len(times.server) == 3
    assert all(0 < ms < 5000 for ms in times.total), times
    # the server's part is found for every move, and is a part
    assert all(ms is not None and 0 <= ms <= total
               for ms, total in zip(times.server, times.total, strict=True)), times


_CONTEXT = ("() => { const v = window.rlprViewer; return v.renderer && {software: v.softwareWebGL, "
            "name: v.webglRenderer, "
            "antialias: v.renderer.getContext().getContextAttributes().antialias}; }")
# viser's world-unit lines (walls, rays, ...) each have a second, translucent fringe object
_FRINGES = ("() => { const v = window.rlprViewer; if (!v.scene) return null; let all = 0, "
            "shown = 0; v.scene.traverse(o => { const d = o.material && o.material.defines; "
            "if (d && 'VISER_LINE_FRINGE' in d) { all++; if (o.visible) shown++; } }); "
            "return all > 0 && {all, shown}; }")


# the hooks tell a GPU from software WebGL by the renderer's name alone: report a GPU's
_FAKE_GPU = """(() => {
  const getParameter = WebGLRenderingContext.prototype.getParameter;
  WebGLRenderingContext.prototype.getParameter = function (name) {
    return name === 0x9246 ? "ANGLE (NVIDIA, NVIDIA GeForce RTX 3060, OpenGL 4.5)"
                           : getParameter.call(this, name);
  };
})();"""


def _canvas_context(browser: BrowserContext, live: LiveApp) -> Any:
    """What the viewer's hooks decided about its WebGL renderer, and the canvas's MSAA."""
    page, _ = open_viewer(browser, live)
    frame = next(f for f in page.frames if "/viewer" in f.url)
    frame.wait_for_function(_CONTEXT, timeout=CONNECT_TIMEOUT_MS)
    frame.wait_for_function(_FRINGES, timeout=CONNECT_TIMEOUT_MS)
    return {**frame.evaluate(_CONTEXT), "fringes": frame.evaluate(_FRINGES)}


def test_software_webgl_draws_without_multisampling(
    live_app: LiveApp, browser: BrowserContext
) -> None:
    """In software WebGL (SwiftShader here) four samples a pixel cost a third of a frame, and
    the lines' antialiasing fringes ~3 ms of a 13-16 ms render: ``static/viewer-hooks.js``
    asks for the canvas's context without MSAA and does not draw the fringes."""
    context = _canvas_context(browser, live_app)
    assert "SwiftShader" in context["name"], context
    assert context["software"] is True and context["antialias"] is False, context
    assert context["fringes"]["shown"] == 0, context


def test_a_gpu_keeps_multisampling(live_app: LiveApp, browser: BrowserContext) -> None:
    browser.add_init_script(_FAKE_GPU)
    context = _canvas_context(browser, live_app)
    fringes = context.pop("fringes")
    assert context == {"software": False, "name": "ANGLE (NVIDIA, NVIDIA GeForce RTX 3060, "
                       "OpenGL 4.5)", "antialias": True}
    assert fringes["shown"] == fringes["all"] > 0  # the lines keep their antialiasing


_ANSWERS = "() => ({...window.rlprViewer.answers})"


def _type_rho_values(browser: BrowserContext, live: LiveApp, values: list[int]) -> Any:
    """Type each rho into its box on a playing session (each is in the session before the
    next); what the viewer's hooks counted of inputs and their answers, before and after."""
    page, viewer = open_viewer(browser, live)
    session = the_session(live)
    session.send(Play()).result(10)
    frame = next(f for f in page.frames if "/viewer" in f.url)
    frame.wait_for_function("() => window.rlprViewer.renderer !== null",
                            timeout=CONNECT_TIMEOUT_MS)
    number = slider_input(viewer, "rho (holes)")
    # an answer to an earlier click (open_viewer's, on the notice) is applied by the next frame
    # drawn: counted before it was, it made one typed value count twice
    frame.wait_for_function("() => { const a = window.rlprViewer.answers; "
                            "return !a.skipApplying || a.applied === a.answered; }",
                            timeout=10_000)
    before = frame.evaluate(_ANSWERS)
    for rho in values:
        number.select_text()
        page.keyboard.insert_text(str(rho))
        wait_for(lambda rho=rho: sessions(live)[0]["sim"]["rho"] == rho, what=f"rho = {rho}")
    page.wait_for_timeout(300)  # longer than a wait for an answer can last
    return before, frame.evaluate(_ANSWERS)


def test_a_typed_value_is_answered_by_the_next_frame_drawn(
    live_app: LiveApp, browser: BrowserContext
) -> None:
    """In software WebGL the page draws no frame between a change in the panel and the frame
    that answers it (``static/viewer-hooks.js``, part 4): every commanded frame carries the
    server's mark, and each typed value ends its wait by an answer, not by running out."""
    before, after = _type_rho_values(browser, live_app, [12, 25, 7])
    assert after["awaited"] - before["awaited"] == 3, (before, after)
    assert after["answered"] - before["answered"] == 3, (before, after)
    assert after["timedOut"] == before["timedOut"], (before, after)
    # and the frame that applies each answer is not drawn: its scene would be the old one
    assert after["applied"] - before["applied"] == 3, (before, after)


_DRAWS = ("() => ({...window.rlprViewer.onDemand, "
          "frame: window.rlprViewer.renderer.info.render.frame, t: performance.now()})")


def _draws_per_second(frame: Any, seconds: float) -> tuple[float, float]:
    """Frames drawn and render calls skipped per second, over ``seconds``."""
    first = frame.evaluate(_DRAWS)
    time.sleep(seconds)
    last = frame.evaluate(_DRAWS)
    elapsed = (last["t"] - first["t"]) / 1000
    return ((last["frame"] - first["frame"]) / elapsed,
            (last["skipped"] - first["skipped"]) / elapsed)


def _playing_at_ten(browser: BrowserContext, live: LiveApp) -> tuple[Page, FrameLocator, Any]:
    """A tab whose session plays at 10 steps/s; the page, its viewer and the viewer's frame."""
    page, viewer = open_viewer(browser, live)
    session = the_session(live)
    frame = next(f for f in page.frames if "/viewer" in f.url)
    frame.wait_for_function("() => window.rlprViewer.renderer !== null",
                            timeout=CONNECT_TIMEOUT_MS)
    session.send(SetSpeed(10.0)).result(10)
    session.send(Play()).result(10)
    time.sleep(1.0)
    return page, viewer, frame


def test_software_webgl_draws_no_frame_it_has_drawn_already(
    live_app: LiveApp, browser: BrowserContext, screenshot: Callable[[Page, str], Path]
) -> None:
    """viser draws for 250 ms after every batch: at 10 steps/s software WebGL drew 60 frames a
    second, 50 of them the same picture (``static/viewer-hooks.js``, part 5)."""
    page, viewer, frame = _playing_at_ten(browser, live_app)
    drawn, skipped = _draws_per_second(frame, 3.0)
    # without part 5 none is skipped (60 drawn here); a slow hour draws fewer and skips fewer
    assert skipped > 0 and drawn < 45, (drawn, skipped)
    the_session(live_app).send(Pause()).result(10)
    # what changes is still drawn: a step of a paused session, and the camera
    canvas = viewer.locator("canvas").first
    page.wait_for_timeout(600)
    still = canvas.screenshot()
    page.wait_for_timeout(600)
    assert canvas.screenshot() == still  # nothing changed, the same picture
    viewer.get_by_role("button", name="Step").click()
    wait_for(lambda: sessions(live_app)[0]["total_steps"] > 0, what="a step")
    page.wait_for_timeout(400)
    stepped = canvas.screenshot()
    assert stepped != still
    box = canvas.bounding_box()
    assert box is not None
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.wheel(0, -400)  # zoom in: viser's camera moves, no batch
    page.wait_for_timeout(800)
    assert canvas.screenshot() != stepped
    screenshot(page, "zoomed")


def test_a_gpu_draws_every_frame_viser_asks_for(live_app: LiveApp,
                                                browser: BrowserContext) -> None:
    browser.add_init_script(_FAKE_GPU)
    _, _, frame = _playing_at_ten(browser, live_app)
    _, skipped = _draws_per_second(frame, 2.0)
    assert skipped == 0


def test_a_gpu_holds_no_frame_back(live_app: LiveApp, browser: BrowserContext) -> None:
    browser.add_init_script(_FAKE_GPU)
    before, after = _type_rho_values(browser, live_app, [12, 25])
    assert after == before  # nothing awaited, nothing held: a GPU's frames are cheap


def test_a_frame_held_for_an_answer_that_never_comes_is_drawn_after_the_wait(
    live_app: LiveApp, browser: BrowserContext
) -> None:
    page, _ = open_viewer(browser, live_app)  # paused: the page seldom draws unasked
    frame = next(f for f in page.frames if "/viewer" in f.url)
    frame.wait_for_function("() => window.rlprViewer.camera !== null", timeout=CONNECT_TIMEOUT_MS)
    page.wait_for_timeout(600)  # viser's frames after the last batch are over
    trials = []
    for _ in range(3):
        drawn = frame.evaluate("""async () => {
          const v = window.rlprViewer, info = v.renderer.info.render, start = info.frame;
          // an input in the panel that the server does not answer, then a frame asked for
          const t0 = performance.now();
          document.querySelector("input").dispatchEvent(new Event("input", {bubbles: true}));
          v.renderer.render(v.scene, v.camera);
          const held = info.frame === start;
          const firstDrawn = await new Promise(done => {
            const look = () => info.frame !== start ? done(performance.now() - t0)
              : performance.now() - t0 > 2000 ? done(null) : requestAnimationFrame(look);
            requestAnimationFrame(look);
          });
          return {held, firstDrawn};
        }""")
        trials.append(drawn)
        page.wait_for_timeout(300)
    # held back while the answer may come (100 ms), then drawn unasked soon after (the
    # median of three: one late animation frame on a busy machine is not a failure; without
    # that draw the next frame came 600-800 ms later, when the page drew for other reasons)
    assert all(t["held"] and t["firstDrawn"] is not None and t["firstDrawn"] >= 100
               for t in trials), trials
    assert sorted(t["firstDrawn"] for t in trials)[1] <= 400, trials


def test_every_commanded_frame_carries_the_answer_mark(live_app: LiveApp,
                                                       browser: BrowserContext) -> None:
    open_viewer(browser, live_app)
    session = the_session(live_app)
    view = live_app.context.hub.view(session.id)
    assert view is not None
    marks = []
    for _ in range(3):
        session.send(Step()).result(10)
        marks.append(wait_for(lambda: (c := view.info.answer.content) not in marks and c,
                              what="a new answer mark"))
    assert all(ANSWER_ATTRIBUTE in mark for mark in marks), marks
    assert not view.info.answer.visible  # a mark, never shown


_QUAD = ("() => { const q = window.rlprViewer.backgroundQuad; "
         "return q && {visible: q.visible, enabled: q.material.uniforms.enabled.value}; }")


def test_viser_background_quad_is_drawn_only_with_an_image(
    live_app: LiveApp, browser: BrowserContext
) -> None:
    """viser's background-image quad ran its shader over the whole canvas in every frame with
    no image set, ~3.5 ms of a software-rendered frame (docs/web.md, "What a frame costs in the
    browser"): ``static/viewer-hooks.js`` hides it while it has nothing to show. An image set
    through viser still shows."""
    page, _ = open_viewer(browser, live_app)
    frame = next(f for f in page.frames if "/viewer" in f.url)
    frame.wait_for_function(_QUAD, timeout=CONNECT_TIMEOUT_MS)
    assert frame.evaluate(_QUAD) == {"visible": False, "enabled": False}
    server = live_app.context.viser_server
    assert server is not None
    server.scene.set_background_image(np.full((8, 8, 3), 200, np.uint8), format="png")
    try:
        frame.wait_for_function(
            "() => { const q = window.rlprViewer.backgroundQuad; return q && q.visible; }",
            timeout=20_000)
        assert frame.evaluate(_QUAD) == {"visible": True, "enabled": True}
    finally:
        server.scene.set_background_image(None)
