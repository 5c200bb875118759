"""The landing page's header and the API page in a real Chromium: what a lecturer meets
before the scene (menus that close, a word for a mistyped link, labels that fit, an API page
that is not blank without internet). One server and one browser for the module."""

from __future__ import annotations

import json

import httpx
import pytest
from playwright.sync_api import BrowserContext, Page, Route, expect

from app.web.server.in_thread import LiveApp
from tests.support.browser import open_viewer, screenshot

pytestmark = pytest.mark.browser

CDN = "https://cdn.jsdelivr.net/**"


def errors_of(page: Page) -> list[str]:
    found: list[str] = []
    page.on("pageerror", lambda error: found.append(str(error)))
    return found


def test_without_internet_the_api_page_is_an_index_of_the_api(
        module_browser: BrowserContext, module_live: LiveApp) -> None:
    page = module_browser.new_page()
    errors = errors_of(page)
    page.route(CDN, lambda route: route.abort("internetdisconnected"))
    page.goto(module_live.url + "docs")
    offline = page.locator("#offline")
    expect(offline).to_be_visible(timeout=15_000)
    expect(offline).to_contain_text("cannot reach")
    spec = httpx.get(module_live.url + "openapi.json", timeout=10).json()
    operations = [(method.upper(), path) for path, item in spec["paths"].items()
                  for method in item if method in ("get", "post", "put", "delete")]
    assert len(operations) > 10
    shown = page.locator("#offline .op .line")
    expect(shown).to_have_count(len(operations))
    lines = [" ".join(text.split()) for text in shown.all_inner_texts()]
    for method, path in operations:
        assert any(line.startswith(f"{method} {path}") for line in lines), (method, path)
    screenshot(page, "api-page-offline")
    assert errors == []
    page.close()


def test_with_internet_the_api_page_is_swagger_ui_on_the_servers_description(
        module_browser: BrowserContext, module_live: LiveApp) -> None:
    """The CDN stands in by a script that records what Swagger UI was asked to show."""
    page = module_browser.new_page()
    errors = errors_of(page)

    def cdn(route: Route) -> None:
        if route.request.url.endswith(".js"):
            route.fulfill(content_type="text/javascript", body=(
                "window.SwaggerUIBundle = (options) => { window.__asked = "
                "{url: options.url, dom_id: options.dom_id}; "
                "document.querySelector(options.dom_id).textContent = 'swagger'; };"
                "window.SwaggerUIBundle.presets = {apis: {}};"
                "window.SwaggerUIBundle.SwaggerUIStandalonePreset = {};"))
        else:
            route.fulfill(content_type="text/css", body="")

    page.route(CDN, cdn)
    page.goto(module_live.url + "docs")
    expect(page.locator("#swagger-ui")).to_have_text("swagger", timeout=15_000)
    asked = page.evaluate("() => window.__asked")
    assert asked == {"url": "/openapi.json", "dom_id": "#swagger-ui"}
    expect(page.locator("#offline")).to_be_hidden()
    assert errors == []
    page.close()


def test_an_open_menu_closes_on_escape_and_on_a_click_in_the_viewer(
        module_browser: BrowserContext, module_live: LiveApp) -> None:
    page, viewer = open_viewer(module_browser, module_live)
    menu = page.locator("#demos ul")
    page.locator("#demos summary").click()
    expect(menu).to_be_visible()
    page.keyboard.press("Escape")
    expect(menu).to_be_hidden()
    page.locator("#lessons summary").click()
    expect(page.locator("#lessons ul")).to_be_visible()
    viewer.locator("canvas[data-engine]").click(position={"x": 40, "y": 300})
    expect(page.locator("#lessons ul")).to_be_hidden()
    page.locator("#demos summary").click()  # Escape pressed in the viewer, too
    expect(menu).to_be_visible()
    viewer.locator("canvas[data-engine]").press("Escape")
    expect(menu).to_be_hidden()
    page.close()


def test_a_mistyped_demo_link_says_so_and_names_the_known_ones(
        module_browser: BrowserContext, module_live: LiveApp) -> None:
    page = module_browser.new_page()
    page.goto(module_live.url + "?demo=trainedd")
    note = page.locator(".note")
    expect(note).to_contain_text('no demo "trainedd"', timeout=15_000)
    known = [d["slug"] for d in httpx.get(module_live.url + "api/teaching",
                                          timeout=10).json()["demos"]]
    for slug in known:
        expect(note).to_contain_text(slug)
    note.locator("button").click()
    expect(note).to_have_count(0)
    page.goto(module_live.url + "?lesson=nope")
    expect(page.locator(".note")).to_contain_text('no lesson "nope"', timeout=15_000)
    page.close()


def test_while_the_kernels_compile_the_page_says_so_and_then_stops(
        module_browser: BrowserContext, module_live: LiveApp) -> None:
    """On a new machine rlpr-lab serve answers at once and compiles in the background:
    /api/health says 'compiling' (faked here: this server's kernels are compiled)."""
    page = module_browser.new_page()
    health = httpx.get(module_live.url + "api/health", timeout=10).json()
    assert health["kernels"] == "ready"
    answers = {"kernels": "compiling"}

    def fake(route: Route) -> None:
        route.fulfill(content_type="application/json", body=json.dumps({**health, **answers}))

    page.route("**/api/health", fake)
    page.goto(module_live.url)
    note = page.locator("#kernels-note")
    expect(note).to_contain_text("Preparing the simulator for this machine", timeout=15_000)
    expect(page.locator("#status")).to_have_attribute("data-state", "loading")
    screenshot(page, "kernels-compiling")
    answers["kernels"] = "ready"  # the page asks again every 2 s while compiling
    expect(note).to_have_count(0, timeout=10_000)
    expect(page.locator("#status")).to_contain_text("new tabs start in")
    page.close()


@pytest.mark.parametrize("width", [1024, 390])
def test_every_button_label_of_the_panel_shows_whole(
        module_browser: BrowserContext, module_live: LiveApp, width: int) -> None:
    """A long lesson title, or a phone's narrow panel: the label wraps, nothing is cut."""
    page, viewer = open_viewer(module_browser, module_live)
    page.set_viewport_size({"width": width, "height": 844})
    lesson = viewer.get_by_role("button", name="GRLPR: one psi_r, many landmark vectors")
    expect(lesson).to_be_visible()
    frame = next(f for f in page.frames if "/viewer/" in f.url)
    page.wait_for_timeout(500)  # the panel's layout after the resize
    cut = frame.evaluate("""() => [...document.querySelectorAll('.mantine-Button-label')]
        .filter((label) => label.offsetParent !== null
                && (label.scrollWidth > label.clientWidth + 1
                    || label.scrollHeight > label.clientHeight + 1
                    || label.closest('button').scrollHeight
                       > label.closest('button').clientHeight + 1))
        .map((label) => label.textContent)""")
    screenshot(page, f"panel-labels-{width}")
    assert cut == [], json.dumps(cut)
    page.close()
