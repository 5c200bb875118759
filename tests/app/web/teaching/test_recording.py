"""Recordings (app.web.teaching.recording): a session's frames kept at most ``fps`` a second
for ``seconds``, one world and variant per recording, written as a folder (the player and the
frames) or a zip; ``rlpr-lab record`` runs a demo into one. The browser test
(tests/browser/test_recording.py) plays a folder from a static server in Chromium."""

from __future__ import annotations

import io
import json
import time
import zipfile
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import pytest

from app.web.session.inbox import Play, SetSpeed
from app.web.session.session import Session
from app.web.session.session_state import Frame
from app.web.session.world_view import load_world_view
from app.web.teaching.recording import (
    FRAME_COLUMNS,
    PLAYER,
    RECORDING_FORMAT,
    Recorder,
    recording_zip,
    write_recording,
)


@pytest.fixture(scope="module")
def frames() -> Iterator[list[Frame]]:
    """Frames of a playing session, as a tab gets them."""
    got: list[Frame] = []
    session = Session("rec", load_world_view("office"), seed=3, publish=got.append)
    session.start()
    try:
        session.send(SetSpeed(200.0))
        session.send(Play()).result(10)
        deadline = time.monotonic() + 20
        while len(got) < 12 and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        session.close()
    assert len(got) >= 12
    yield got


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_frames_are_kept_at_most_fps_a_second_until_the_time_is_up(frames: list[Frame]
                                                                   ) -> None:
    clock = Clock()
    recorder = Recorder(1.0, fps=10, clock=clock)
    for k in range(60):  # a frame every 25 ms for 1.5 s
        clock.now = 100.0 + 0.025 * k
        recorder.add(frames[k % len(frames)])
    assert recorder.done and recorder.ended == "1 s recorded"
    recording = recorder.recording()
    times = [row[0] for row in recording["frames"]]
    assert times == pytest.approx([k / 10 for k in range(11)])  # 0 s to 1 s, every 0.1 s
    assert recording["format"] == RECORDING_FORMAT and recording["columns"] == list(FRAME_COLUMNS)


def test_a_row_is_what_the_frame_showed(frames: list[Frame]) -> None:
    frame = frames[-1]
    recorder = Recorder(5.0, clock=Clock())
    recorder.add(frame)
    recording = recorder.recording()
    row = dict(zip(recording["columns"], recording["frames"][0], strict=True))
    x, y, _ = frame.state.pose
    assert (row["x"], row["y"]) == (round(x, 3), round(y, 3))
    assert row["psi_r"] == frame.rlpr and row["status"] == frame.state.status
    assert obs_rays(frame) == row["rays"]
    assert len(row["pieces"]) == len(frame.observation.lines_world)  # type: ignore[union-attr]
    assert sorted(recording["lit"]) == [str(frame.rlpr)]
    assert recording["world"]["name"] == "office"
    assert len(recording["world"]["walls"]) == len(frame.world.arrays.walls)
    assert len(recording["bits"]) == 11 and len(recording["regions"]) == 13


def obs_rays(frame: Frame) -> list[list[float]]:
    obs = frame.observation
    assert obs is not None
    return [[round(float(e[0]), 3), round(float(e[1]), 3), int(m), int(d)]
            for e, m, d in zip(obs.ray_ends, obs.landmarks, obs.ray_dropped, strict=True)]


def test_another_world_or_variant_ends_the_recording(frames: list[Frame]) -> None:
    clock = Clock()
    recorder = Recorder(10.0, clock=clock)
    recorder.add(frames[0])
    clock.now += 0.5
    recorder.add(replace(frames[1], variant="split"))
    assert recorder.ended == "the variant changed"
    assert len(recorder.recording()["frames"]) == 1


def test_an_unarmed_recorder_waits_and_a_silent_one_ends_on_time(frames: list[Frame]) -> None:
    clock = Clock()
    recorder = Recorder(1.0, clock=clock, armed=False)
    recorder.add(frames[0])
    assert recorder.frames == 0
    recorder.arm()
    recorder.add(frames[0])
    clock.now += 2.0  # a paused tab publishes nothing
    assert recorder.wait(0.0) and recorder.ended == "1 s recorded"
    with pytest.raises(ValueError, match="nothing recorded"):
        Recorder(1.0).recording()


@pytest.mark.parametrize(("seconds", "fps", "message"), [
    (0, 15, "seconds: expected more than 0"), (601, 15, "at most 600"),
    (10, 0.5, "fps: expected 1 to 60"),
])
def test_bad_durations_are_named(seconds: float, fps: float, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Recorder(seconds, fps)


def test_the_folder_and_the_zip_hold_the_player_and_the_frames(
        frames: list[Frame], tmp_path: Path) -> None:
    recorder = Recorder(5.0, clock=Clock())
    recorder.add(frames[0])
    recording = recorder.recording()
    written = write_recording(tmp_path / "out", recording)
    assert [p.name for p in written] == ["index.html", "recording.js"]
    assert written[0].read_bytes() == PLAYER.read_bytes()
    script = written[1].read_text()
    body = script.split("window.RLPR_RECORDING = ", 1)[1].rstrip().removesuffix(";")
    assert json.loads(body) == recording
    with zipfile.ZipFile(io.BytesIO(recording_zip(recording))) as archive:
        assert sorted(archive.namelist()) == ["rlpr-recording/index.html",
                                              "rlpr-recording/recording.js"]
    with pytest.raises(ValueError, match="exists and is not a folder"):
        write_recording(written[0], recording)


def test_record_runs_a_demo_into_a_folder(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    from app.cli import main

    out = tmp_path / "rec"
    assert main(["record", "--demo", "trained", "--seconds", "1.5", "--out", str(out),
                 "--data-dir", str(tmp_path / "data")]) == 0
    said = capsys.readouterr().out
    assert said.startswith(f"{out / 'index.html'}: ") and "'Trained robot in office'" in said
    script = (out / "recording.js").read_text()
    recording = json.loads(script.split(" = ", 1)[1].rstrip().removesuffix(";"))
    assert recording["title"] == "Trained robot in office"
    assert recording["setting"]["policy"].startswith("office-grlpr")  # the demo's, not before
    assert len(recording["frames"]) >= 5 and recording["ended"] == "1.5 s recorded"


@pytest.mark.parametrize(("argv", "message"), [
    (["--demo", "traned"], "--demo: no demo 'traned' (did you mean 'trained'?)"),
    (["--demo", "trained", "--seconds", "0"], "--seconds: expected more than 0"),
])
def test_record_names_a_bad_argument(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                     argv: list[str], message: str) -> None:
    from app.cli import main

    assert main(["record", *argv, "--out", str(tmp_path / "rec")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "rec").exists()
