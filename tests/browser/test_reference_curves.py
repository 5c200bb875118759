"""The reference behind the background training's curve, in a real Chromium (issue 30, item
4): the band of our 5 seeds and the paper's level are drawn for the session's reading and
noise, the note under the plot says which is which, and the checkbox hides them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import Frame, expect

from app.web.session.inbox import SetLearnConfig
from app.web.session.livecurve import REFERENCE_LABEL
from rlpr.qlambda import LearnConfig
from tests.support.browser import (
    chromium,
    live_server,
    newest_session,
    open_viewer,
    screenshot,
    wait_for,
)

pytestmark = pytest.mark.browser
TITLE = "test blocks (greedy, fixed starts)"
EPISODES = 500
CHART = """(title) => {
  for (const {chart} of Object.values(window.__viserTestpoints?.uplots ?? {})) {
    if (chart.root.querySelector('.u-title')?.textContent !== title) continue;
    return chart.series.map((s, i) => [s.label, s.show,
                                       Array.from(chart.data[i]).filter(Number.isFinite).length]);
  }
  return null;
}"""
"""Every series of the uPlot titled ``title``: label, shown, how many finite values it draws
(viser registers its charts under ``window.__viserTestpoints``)."""


def _series(viewer: Frame) -> dict[str, tuple[bool, int]]:
    found: list[list[Any]] | None = viewer.evaluate(CHART, TITLE)
    return {} if found is None else {label: (show, finite) for label, show, finite in found}


@pytest.mark.slow(seconds=10)  # a server, a Chromium and 500 episodes of training
def test_the_reference_is_drawn_behind_the_curve_and_the_checkbox_hides_it(
        tmp_path: Path) -> None:
    with live_server(tmp_path / "data") as live, \
            chromium(viewport={"width": 1024, "height": 900}) as browser:  # plot and note
        page, viewer = open_viewer(browser, live)
        session = newest_session(live)
        controller = live.context.hub.controller(session.id)
        assert controller is not None
        session.send(SetLearnConfig(LearnConfig(grlpr=True))).result(10)  # as the 5 seeds
        controller.train(EPISODES)
        blocks = EPISODES // 100
        wait_for(lambda: len(controller.curve) == blocks, timeout=60, what="the test blocks")
        frame = next(f for f in page.frames if "/viewer/" in f.url)
        drawn = wait_for(lambda: (s := _series(frame)) and s["success"][1] == blocks and s,
                         what="the curve drawn")
        # the band (min, mean, max) and the paper's level at every test block, shown
        for label in ("5 seeds min", "mean", "max", "paper"):
            assert drawn[label] == (True, blocks), (label, drawn)
        note = viewer.get_by_text("Blue band: our 5 seeds (calibrated, perfect lines)")
        expect(note).to_be_visible()
        expect(note).to_contain_text("Dotted: the paper's Fig. 5, 95 % after 40,000 episodes")
        note.scroll_into_view_if_needed()
        page.wait_for_timeout(500)  # uPlot draws on the next animation frame
        screenshot(page, "reference-shown")

        viewer.get_by_role("checkbox", name=REFERENCE_LABEL).uncheck()
        hidden = wait_for(lambda: (s := _series(frame)) and not s["paper"][0] and s,
                          what="the reference hidden")
        assert [hidden[k][0] for k in ("5 seeds min", "mean", "max", "paper")] == [False] * 4
        assert hidden["success"] == (True, blocks) and hidden["collisions"][0]
        expect(note).to_have_count(0)
        page.wait_for_timeout(500)
        screenshot(page, "reference-hidden")
