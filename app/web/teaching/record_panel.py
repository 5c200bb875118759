"""The panel's "Record this tab": record what the tab shows for a few seconds, then download
it as a zip of the folder ``rlpr-lab record`` writes (index.html plays it, no server).

The recorder follows the tab's frames (the same ones the scene is drawn from) from the click
on; a watcher thread updates the line under the button and, when the time is up, offers the
download. A new world or region variant ends a recording early (it keeps one of each).
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import viser

from app.web.panel.view import SessionView
from app.web.teaching.recording import Recorder, recording_zip

DURATIONS = ("10 s", "30 s", "60 s")
RECORD, DOWNLOAD = "Record", "Download recording"
Download = Callable[[str, bytes], None]


class RecordPanel:
    """"Record" for N seconds, then "Download recording"."""

    def __init__(self, gui: viser.GuiApi, view: SessionView, download: Download | None,
                 order: float) -> None:
        self._view, self._download = view, download
        self._lock = threading.Lock()
        self.recorder: Recorder | None = None
        self.zip: bytes | None = None
        self.folder = gui.add_folder("Record this tab", order=order, expand_by_default=False,
                                     visible=download is not None)
        with self.folder:
            self.duration = gui.add_dropdown("Record for", DURATIONS, initial_value="30 s")
            self.record = gui.add_button(RECORD, icon=viser.Icon.PLAYER_RECORD,
                                         hint="Record what this tab shows, then download a "
                                         "folder that plays in any browser, no server")
            self.status = gui.add_markdown("A recording plays without a server: unzip it, open "
                                           "index.html (or put the folder on a course page).")
            self.get = gui.add_button(DOWNLOAD, icon=viser.Icon.DOWNLOAD, visible=False)
        self.record.on_click(self._on_record)
        self.get.on_click(self._on_get)

    def _on_record(self, event: viser.GuiEvent) -> None:
        if event.client_id is not None:
            self.start()

    def _on_get(self, event: viser.GuiEvent) -> None:
        if event.client_id is not None:
            self.send()

    def start(self, seconds: float | None = None) -> Recorder:
        """Record for ``seconds`` (default: the dropdown's) from the next frame on."""
        seconds = seconds or float(str(self.duration.value).split()[0])
        recorder = Recorder(seconds, title="Recorded in RLPR Lab",
                            caption="What one tab of rlpr-lab serve showed.")
        with self._lock:
            if self.recorder is not None and not self.recorder.done:
                self.recorder.finish("a new recording started")
            self.recorder, self.zip = recorder, None
        self.get.visible = False
        self.record.disabled = True
        self._view.frame_followers.append(recorder.add)
        threading.Thread(target=self._watch, args=(recorder,), daemon=True,
                         name="recording").start()
        return recorder

    def _watch(self, recorder: Recorder) -> None:
        while not recorder.done and not recorder.wait(0.5):
            self.status.content = (f"Recording: {recorder.frames} frames of up to "
                                   f"{recorder.seconds:g} s ...")
        if recorder.add in self._view.frame_followers:
            self._view.frame_followers.remove(recorder.add)
        self.record.disabled = False
        with self._lock:
            if recorder is not self.recorder:
                return  # replaced meanwhile
        try:
            recording = recorder.recording()
        except ValueError as error:
            self.status.content = f"**Not recorded:** {error}"
            return
        data = recording_zip(recording)
        with self._lock:
            self.zip = data
        self.status.content = (f"Recorded {len(recording['frames'])} frames, "
                               f"{recording['seconds']:.1f} s ({recording['ended']}): "
                               f"{len(data) / 1024:.0f} KiB.")
        self.get.label = f"{DOWNLOAD} ({len(data) / 1024:.0f} KiB)"
        self.get.visible = True

    def send(self) -> None:
        with self._lock:
            data = self.zip
        if data is not None and self._download is not None:
            self._download("rlpr-recording.zip", data)

    def remove(self) -> None:
        with self._lock:
            recorder = self.recorder
        if recorder is not None:
            recorder.finish("the tab closed")
        self.folder.remove()
