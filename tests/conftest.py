"""Shared fixtures: a private data folder for every test and the web app on a free port in a
thread. The real-Chromium fixtures are in ``tests/browser/conftest.py``; helpers the tests
import are in ``tests/support/`` (on pytest's path).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from app.web import WebSettings
from app.web.server.in_thread import LiveApp, serve_in_thread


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
