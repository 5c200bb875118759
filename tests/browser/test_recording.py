"""Recordings in a real Chromium: a folder written by ``rlpr-lab record`` plays from a plain
static server (no server of ours): it plays, pauses, scrubs to a frame and shows that frame's
bits; and the panel's "Record this tab" hands the browser a zip of such a folder."""

from __future__ import annotations

import functools
import http.server
import io
import json
import threading
import zipfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import BrowserContext, expect

from app.web.server.in_thread import LiveApp
from tests.support.browser import newest_session, open_viewer, screenshot, wait_for

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from app.cli import main

    out = tmp_path_factory.mktemp("recording")
    assert main(["record", "--demo", "trained", "--seconds", "3", "--out", str(out),
                 "--data-dir", str(out / "data")]) == 0
    return out


@pytest.fixture(scope="module")
def static_url(folder: Path) -> Iterator[str]:
    """The folder on a plain static web server, as a course page would host it."""
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


def recording_of(folder: Path) -> dict[str, object]:
    script = (folder / "recording.js").read_text()
    return json.loads(script.split(" = ", 1)[1].rstrip().removesuffix(";"))  # type: ignore


def test_a_recording_plays_from_a_static_server(
        module_browser: BrowserContext, folder: Path, static_url: str) -> None:
    page = module_browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(static_url)  # index.html
    recording = recording_of(folder)
    frames = recording["frames"]
    assert isinstance(frames, list) and len(frames) >= 10
    expect(page.locator("#title")).to_have_text("Trained robot in office")
    wait_for(lambda: page.evaluate("window.rlprPlayer.frame") >= 5, timeout=15,
             what="the recording playing")
    page.locator("#play").click()  # pause
    expect(page.locator("#play")).to_have_text("Play")
    paused = page.evaluate("window.rlprPlayer.frame")
    page.wait_for_timeout(600)
    assert page.evaluate("window.rlprPlayer.frame") == paused
    k = len(frames) // 2
    page.locator("#scrub").fill(str(k))  # scrub: the range input to frame k
    wait_for(lambda: page.evaluate("window.rlprPlayer.frame") == k, what=f"frame {k}")
    columns = recording["columns"]
    assert isinstance(columns, list)
    code = frames[k][columns.index("psi_r")]
    for bit in range(len(recording["bits"])):  # type: ignore[arg-type]
        expect(page.locator(f'.chip[data-bit="{bit}"]')).to_have_attribute(
            "data-on", str(code >> bit & 1))
    step = frames[k][columns.index("step")]
    expect(page.locator("#status")).to_contain_text(f"step {step} ·")
    screenshot(page, "recording-scrubbed")
    page.locator("#play").click()
    wait_for(lambda: page.evaluate("window.rlprPlayer.frame") != k, timeout=10,
             what="playing again")
    assert errors == []
    page.close()


def test_a_page_without_its_frames_says_so(module_browser: BrowserContext,
                                           static_url: str, folder: Path) -> None:
    (folder / "alone").mkdir(exist_ok=True)
    (folder / "alone" / "index.html").write_bytes((folder / "index.html").read_bytes())
    page = module_browser.new_page()
    page.goto(static_url + "alone/index.html")
    expect(page.locator("#problem")).to_contain_text("recording.js is missing")
    page.close()


def test_the_panel_records_the_tab_and_hands_over_a_zip(
        module_browser: BrowserContext, module_live: LiveApp, tmp_path: Path) -> None:
    page, viewer = open_viewer(module_browser, module_live)
    session = newest_session(module_live)
    panel = module_live.context.hub.panel(session.id)
    assert panel is not None
    viewer.get_by_role("button", name="Play", exact=True).click()
    viewer.get_by_text("Record this tab", exact=True).click()  # open the folder
    recorder = panel.teaching.recording.start(2.0)  # as "Record" does, shorter
    download_button = viewer.get_by_role("button", name="Download recording")
    expect(download_button).to_be_visible(timeout=20_000)
    assert recorder.frames > 3
    with page.expect_download() as info:
        download_button.click()
    path = tmp_path / "got.zip"
    info.value.save_as(path)
    assert info.value.suggested_filename == "rlpr-recording.zip"
    with zipfile.ZipFile(io.BytesIO(path.read_bytes())) as archive:
        assert sorted(archive.namelist()) == ["rlpr-recording/index.html",
                                              "rlpr-recording/recording.js"]
        script = archive.read("rlpr-recording/recording.js").decode()
    frames = json.loads(script.split(" = ", 1)[1].rstrip().removesuffix(";"))["frames"]
    assert len(frames) == recorder.frames
    screenshot(page, "recording-panel")
    page.close()
