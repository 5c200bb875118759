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


@pytest.fixture(scope="session")
def office_policy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """policy.npz of 4000 GRLPR episodes in office (seed 0, a few seconds), trained once for
    the whole run and shared by its workers (tests/support/once.py). Read it; do not change it."""
    from tests.support.once import made_once

    def train(path: Path) -> None:
        from rlpr.policy import save_policy
        from rlpr.qlambda import LearnConfig
        from rlpr.runs import policy_meta
        from rlpr.training import TrainConfig, new_state, run_training
        from sim.loading import load_world

        config = TrainConfig(episodes=4000, seed=0, learn=LearnConfig(grlpr=True))
        state = run_training(new_state(config, load_world("office")))
        save_policy(path, state.table, policy_meta(state))

    return made_once(tmp_path_factory, "office-grlpr-4000.npz", train)


@pytest.fixture
def web_settings(tmp_path: Path) -> WebSettings:
    """Override in a test module (or parametrize) for other modes, e.g. ``shared=True``.
    The data folder is the test's own (saved policies never reach the user's)."""
    return WebSettings(port=0, max_jobs=1, data_dir=tmp_path / "data")


@pytest.fixture
def live_app(web_settings: WebSettings) -> Iterator[LiveApp]:
    with serve_in_thread(web_settings) as live:
        yield live


SLOW_DEFAULT_SECONDS = 10.0
"""What a test marked ``@pytest.mark.slow`` without ``seconds=`` is taken to last."""


def expected_seconds(item: pytest.Item) -> float:
    """How long ``item`` is expected to take: ``@pytest.mark.slow(seconds=N)`` says so (the
    durations the suite prints, ``--durations``, tell what to write there); other browser
    tests a few seconds each, the rest well under one."""
    mark = item.get_closest_marker("slow")
    if mark is not None:
        return float(mark.kwargs.get("seconds", SLOW_DEFAULT_SECONDS))
    return 3.0 if item.get_closest_marker("browser") is not None else 0.0


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Longest first (stable otherwise): on both cores (``-n auto --dist load
    --maxschedchunk 1``) an idle worker takes the next test in this order, so the long tests
    start at once and the short ones fill in around them, instead of one long test starting
    last and keeping the run waiting."""
    items.sort(key=lambda item: -expected_seconds(item))


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    """A test that is not a browser test runs with the worker's Chromium stopped: its
    Playwright keeps an asyncio loop running in this thread, beside which ``asyncio.run()``
    refuses to start. (Tests run longest first, so most browser tests run one after the
    other and share one Chromium; see tests/support/browser.py.)"""
    if item.get_closest_marker("browser") is None:
        _stop_worker_browser()


def pytest_sessionfinish() -> None:
    _stop_worker_browser()


def _stop_worker_browser() -> None:
    """Stop the worker's Chromium, if a browser test started it (tests/support/browser.py)."""
    import sys

    browsers = sys.modules.get("tests.support.browser")
    if browsers is not None:
        browsers.stop_worker_browser()
