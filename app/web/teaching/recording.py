"""Recordings that play without a server: what a tab showed (the robot, its rays, the detected
pieces, the RLPR regions lit by psi_r, the bits, the Q values), frame by frame, in a folder a
course page can host as it is.

A :class:`Recorder` follows a session's frames (the panel's "Record", or ``rlpr-lab
record`` on a session of its own) and keeps at most ``fps`` of them a second. The folder it
writes (:func:`write_recording`, or :func:`recording_zip` for the panel's download) holds
``index.html`` (``static/player.html``: a canvas player with play, pause, scrub and speed, no
library, no server) and ``recording.js`` (the frames, as ``window.RLPR_RECORDING = {...}``: a
script, not JSON to fetch, so the folder also plays from ``file://``). Numbers are rounded
to what the screen can show (mm, milliradians, three digits of Q).

A recording keeps one world and one region variant: a change of either (a demo switching
worlds, a new learner in the other variant) ends it, and the recording says so.
"""

from __future__ import annotations

import io
import json
import threading
import time
import zipfile
from pathlib import Path
from typing import Any

from app.web.scene.overlays import (
    DROPPED_COLOUR,
    NOTHING_COLOUR,
    display_region_config,
    lit_regions,
)
from app.web.scene.world_scene import GOAL_COLOUR, LANDMARK_COLOURS, NO_LANDMARK_COLOUR
from app.web.session.session_state import Frame
from rlpr.regions import NEAR, bit_labels, regions, tau_prime_pairs
from sim.atomic import atomic_write_bytes
from sim.config import ACTION_NAMES

RECORDING_FORMAT = "rlpr-lab-recording/1"
PLAYER = Path(__file__).resolve().parents[3] / "static" / "player.html"
DEFAULT_FPS = 15.0
MAX_SECONDS = 600.0


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def _round(values: Any, digits: int) -> list[Any]:
    return [round(float(v), digits) for v in values]


class Recorder:
    """Keeps a session's frames for ``seconds`` (at most ``fps`` a second), then stops."""

    def __init__(self, seconds: float, fps: float = DEFAULT_FPS, title: str = "",
                 caption: str = "", clock: Any = time.monotonic, armed: bool = True) -> None:
        """``armed``: keep frames from the first one on (False: from :meth:`arm`, once the
        scene is set up)."""
        if not 0 < seconds <= MAX_SECONDS:
            raise ValueError(f"seconds: expected more than 0 and at most {MAX_SECONDS:g}, "
                             f"found {seconds:g}")
        if not 1 <= fps <= 60:
            raise ValueError(f"fps: expected 1 to 60 frames a second, found {fps:g}")
        self.seconds, self.fps, self.title, self.caption = seconds, fps, title, caption
        self._clock = clock
        self.armed = armed
        self._lock = threading.Lock()
        self._start: float | None = None
        self._meta: dict[str, Any] | None = None
        self._key: tuple[str, str] | None = None  # (world, variant) of the recording
        self._frames: list[list[Any]] = []
        self._codes: set[int] = set()
        self._ended = threading.Event()
        self.ended: str | None = None
        """Why the recording ended, once it has ("30 s recorded", "the world changed")."""

    @property
    def done(self) -> bool:
        return self.ended is not None

    @property
    def frames(self) -> int:
        with self._lock:
            return len(self._frames)

    def add(self, frame: Frame) -> None:
        """A frame the session published (any thread); kept if it is due."""
        if not self.armed or self.ended is not None or frame.observation is None:
            return
        now = self._clock()
        with self._lock:
            if self._start is None:
                self._start = now
                self._key = (frame.world.name, frame.variant)
                self._meta = _meta(frame)
            elapsed = now - self._start
            world, variant = self._key or ("", "")
            if (frame.world.name, frame.variant) != (world, variant):
                self._end(f"the {'world' if frame.world.name != world else 'variant'} changed")
                return
            if elapsed > self.seconds:
                self._end(f"{self.seconds:g} s recorded")
                return
            if self._frames and elapsed - self._frames[-1][0] < 0.999 / self.fps:
                return
            self._frames.append(_frame_row(frame, elapsed))
            self._codes.add(frame.rlpr)

    def arm(self) -> None:
        self.armed = True

    def finish(self, why: str = "stopped") -> None:
        with self._lock:
            self._end(why)

    def _end(self, why: str) -> None:
        if self.ended is None:
            self.ended = why
            self._ended.set()

    def wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for the end; True once ended (the time is up also when
        no frame came since: a paused tab publishes none)."""
        self._ended.wait(timeout)
        with self._lock:
            if self._start is not None and self._clock() - self._start > self.seconds:
                self._end(f"{self.seconds:g} s recorded")
        return self.done

    def recording(self) -> dict[str, Any]:
        """Everything the player needs (``ValueError`` if no frame came)."""
        with self._lock:
            if self._meta is None or not self._frames:
                raise ValueError("nothing recorded: the session showed no frame (is it "
                                 "playing?)")
            variant = self._key[1] if self._key else "eq1"
            lit = {str(code): sorted(lit_regions(variant, code)[0])  # type: ignore[arg-type]
                   for code in sorted(self._codes)}
            return {"format": RECORDING_FORMAT, "title": self.title, "caption": self.caption,
                    "fps": self.fps, "seconds": round(self._frames[-1][0], 3),
                    "ended": self.ended or "stopped", **self._meta, "lit": lit,
                    "columns": list(FRAME_COLUMNS), "frames": list(self._frames)}


FRAME_COLUMNS = ("t", "x", "y", "theta", "psi_r", "status", "episode", "step", "goals",
                 "collisions", "q", "rays", "pieces")
"""One row per frame: seconds, pose (m, rad), psi_r, the step's status (running, goal,
collision, timeout), episode and step, the learner's goals and collisions, Q of the
observation (fine + coarse), the scans ``[end x, end y, landmark, dropped]`` and the detected
pieces ``[x0, y0, x1, y1]`` in the world frame."""


def _frame_row(frame: Frame, elapsed: float) -> list[Any]:
    state, obs = frame.state, frame.observation
    assert obs is not None
    x, y, theta = state.pose
    q = frame.q_fine + frame.q_coarse if frame.grlpr else frame.q_fine
    rays = [[round(float(ex), 3), round(float(ey), 3), int(landmark), int(dropped)]
            for (ex, ey), landmark, dropped in zip(obs.ray_ends, obs.landmarks,
                                                   obs.ray_dropped, strict=True)]
    pieces = [_round(row, 3) for row in obs.lines_world]
    return [round(elapsed, 3), round(x, 3), round(y, 3), round(theta, 4), int(frame.rlpr),
            state.status, state.episode, state.steps, state.goals, state.collisions,
            _round(q, 3), rays, pieces]


def _meta(frame: Frame) -> dict[str, Any]:
    """What stays for the whole recording: the world, the regions, the bits, the colours."""
    state, world = frame.state, frame.world
    arrays = world.arrays
    sim = state.sim
    config = display_region_config(sim.robot_radius, state.near_depth)  # as the scene shows
    variant = frame.variant
    return {
        "world": {"name": world.name, "bounds": _round(arrays.bounds, 3),
                  "walls": [[*_round(w, 3), int(m)] for w, m in zip(arrays.walls,
                                                                     arrays.landmarks,
                                                                     strict=True)],
                  "goal": [_round(p, 3) for p in arrays.goal]},
        "robot_radius": sim.robot_radius,
        "variant": variant,
        "regions": [{"name": r.name, "near": r.name in NEAR,
                     "vertices": [_round(v, 3) for v in r.vertices]}
                    for r in regions(variant, config)],
        "bits": bit_labels(variant),
        "pairs": [list(pair) for pair in tau_prime_pairs(variant)],
        "actions": list(ACTION_NAMES[:sim.num_actions]),
        "colours": {"landmarks": [_hex(c) for c in LANDMARK_COLOURS],
                    "no_landmark": _hex(NO_LANDMARK_COLOUR), "nothing": _hex(NOTHING_COLOUR),
                    "dropped": _hex(DROPPED_COLOUR), "goal": _hex(GOAL_COLOUR)},
        "setting": {"reading": state.reading, "policy": state.policy,
                    "learning": state.learning, "rho": sim.rho,
                    "prolongation": sim.prolongation, "sigma": sim.sigma},
    }


def recording_files(recording: dict[str, Any]) -> dict[str, bytes]:
    """The folder's files: the player and the frames."""
    data = json.dumps(recording, separators=(",", ":"), allow_nan=False)
    script = f"// {RECORDING_FORMAT}: played by index.html beside it\n" \
             f"window.RLPR_RECORDING = {data};\n"
    return {"index.html": PLAYER.read_bytes(), "recording.js": script.encode()}


def write_recording(out: Path, recording: dict[str, Any]) -> list[Path]:
    """Write the folder (created if missing; each file written atomically)."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, data in recording_files(recording).items():
        atomic_write_bytes(out / name, data)
        written.append(out / name)
    return written


def recording_zip(recording: dict[str, Any], folder: str = "rlpr-recording") -> bytes:
    """The folder as a zip (the panel's download): unpack it, open index.html."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in recording_files(recording).items():
            archive.writestr(f"{folder}/{name}", data)
    return buffer.getvalue()
