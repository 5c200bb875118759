"""Shared fixtures: a private data folder for every test, the web app on a free port in a
thread, and a real Chromium.

Browser tests are marked ``@pytest.mark.browser`` and are never skipped: a missing
Chromium is an error. Screenshots go to ``tests/artifacts/`` (git-ignored).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import BrowserContext, Page, Playwright, sync_playwright

from app.web import WebSettings
from app.web.server.in_thread import CHROMIUM, CHROMIUM_ARGS, LiveApp, serve_in_thread

ARTIFACTS = Path(__file__).resolve().parent / "artifacts"
VIEWPORT = {"width": 1024, "height": 700}


@pytest.fixture(autouse=True)
def _private_user_data(tmp_path_factory: pytest.TempPathFactory,
                       monkeypatch: pytest.MonkeyPatch) -> None:
    """Nothing a test does reaches the user's own data folder (platformdirs reads this)."""
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path_factory.mktemp("xdg-data")))


@pytest.fixture
def web_settings(tmp_path: Path) -> WebSettings:
    """Override in a test module (or parametrize) for other modes, e.g. ``shared=True``.
    The data folder is the test's own (saved policies never reach the user's)."""
    return WebSettings(port=0, max_jobs=1, data_dir=tmp_path / "data")


@pytest.fixture
def live_app(web_settings: WebSettings) -> Iterator[LiveApp]:
    with serve_in_thread(web_settings) as live:
        yield live


@pytest.fixture
def browser(tmp_path: Path) -> Iterator[BrowserContext]:
    """A fresh headless Chromium (own profile directory) with one 1024x700 context."""
    if not CHROMIUM.is_file():
        pytest.fail(f"browser tests need Chromium at {CHROMIUM} (apt-get install -y chromium)")
    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(tmp_path / "chromium-profile"), executable_path=str(CHROMIUM),
            args=CHROMIUM_ARGS, headless=True, viewport=VIEWPORT,  # type: ignore[arg-type]
        )
        try:
            yield context
        finally:
            context.close()


@pytest.fixture
def screenshot(request: pytest.FixtureRequest) -> Callable[[Page, str], Path]:
    """``screenshot(page, "step")`` saves tests/artifacts/<test>-<step>.png and returns it."""

    def take(page: Page, step: str) -> Path:
        ARTIFACTS.mkdir(exist_ok=True)
        path = ARTIFACTS / f"{request.node.name}-{step}.png"
        page.screenshot(path=str(path))
        return path

    return take


# --- module-scoped app and browser for the teaching tests (tests/browser_support.py) --------
@pytest.fixture(scope="module")
def module_live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveApp]:
    """The app for a whole test module (its own data folder)."""
    from browser_support import live_server

    with live_server(tmp_path_factory.mktemp("data")) as app:
        yield app


@pytest.fixture(scope="module")
def module_playwright() -> Iterator[Playwright]:
    from browser_support import playwright_session

    with playwright_session() as session:
        yield session


@pytest.fixture(scope="module")
def module_browser(module_playwright: Playwright, tmp_path_factory: pytest.TempPathFactory
                   ) -> Iterator[BrowserContext]:
    """One Chromium (1024 x 700) for a whole test module."""
    from browser_support import chromium

    with chromium(module_playwright, tmp_path_factory.mktemp("profile")) as context:
        yield context


@pytest.fixture(scope="module")
def module_tab(module_browser: BrowserContext, module_live: LiveApp) -> tuple[Page, Any, Any]:
    """The landing page connected, its viewer frame, and the tab's session."""
    from browser_support import newest_session, open_viewer

    page, viewer = open_viewer(module_browser, module_live)
    return page, viewer, newest_session(module_live)
