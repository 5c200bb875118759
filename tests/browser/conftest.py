"""The real-Chromium fixtures: a fresh context per test, or one context and one app for a
whole module (the teaching tests), and screenshots.

Browser tests are marked ``@pytest.mark.browser`` and are never skipped: a missing
Chromium is an error. Screenshots go to ``tests/artifacts/`` (git-ignored). Each pytest-xdist
worker starts one Chromium, at its first browser test, and every context is one of it
(``tests/support/browser.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import BrowserContext, Page

from app.web.server.in_thread import LiveApp


@pytest.fixture
def browser() -> Iterator[BrowserContext]:
    """A fresh context (1024 x 700) of this worker's headless Chromium."""
    from tests.support.browser import chromium

    with chromium() as context:
        yield context


@pytest.fixture
def screenshot(request: pytest.FixtureRequest) -> Callable[[Page, str], Path]:
    """``screenshot(page, "step")`` saves tests/artifacts/<test>-<step>.png and returns it."""
    from tests.support.browser import screenshot

    def take(page: Page, step: str) -> Path:
        return screenshot(page, f"{request.node.name}-{step}")

    return take


# --- module-scoped app and browser for the teaching tests (tests/support/browser.py) ---
@pytest.fixture(scope="module")
def module_live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveApp]:
    """The app for a whole test module (its own data folder)."""
    from tests.support.browser import live_server

    with live_server(tmp_path_factory.mktemp("data")) as app:
        yield app


@pytest.fixture(scope="module")
def module_browser() -> Iterator[BrowserContext]:
    """One context (1024 x 700) of the worker's Chromium for a whole test module."""
    from tests.support.browser import chromium

    with chromium() as context:
        yield context


@pytest.fixture(scope="module")
def module_tab(module_browser: BrowserContext, module_live: LiveApp) -> tuple[Page, Any, Any]:
    """The landing page connected, its viewer frame, and the tab's session."""
    from tests.support.browser import newest_session, open_viewer

    page, viewer = open_viewer(module_browser, module_live)
    return page, viewer, newest_session(module_live)
