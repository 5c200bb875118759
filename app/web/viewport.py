"""Keep each browser's camera fitted to the world, whatever the size of its canvas.

Every client reports its canvas size with its camera (``client.camera.image_width`` and
``image_height``); when the size changes (the page loads, the window or the phone turns, the
panel is docked or undocked) the camera is fitted again: straight down, the whole world in
view, centred. On a narrow screen (a phone) viser shows the panel as a sheet over the bottom
of the view: the panel starts minimized there (a bar at the bottom; tap it to open), and the
world is fitted into the part of the canvas above that bar. A person's own zoom or orbit
keeps the size, so it is left alone.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable

import numpy as np
import viser

from app.web.scene import CAMERA_FOV

NARROW = 576
"""Canvas width (px) below which viser lays the panel out as a bottom sheet (Mantine's "xs"
breakpoint, 36em)."""
BOTTOM_BAR = 64
"""Height (px) of the minimized bottom sheet on a narrow screen (3.5em plus its margin)."""
MARGIN = 1.08
"""The world's half extent is fitted with this much room around it."""


def camera_for(bounds: np.ndarray, width: int, height: int, *, bottom: int = 0,
               fov: float = CAMERA_FOV) -> tuple[np.ndarray, np.ndarray]:
    """Camera position and look-at point showing ``bounds`` (xmin, ymin, xmax, ymax) from
    above in a ``width`` x ``height`` canvas whose lowest ``bottom`` pixels are covered."""
    xmin, ymin, xmax, ymax = (float(v) for v in bounds)
    width, height = max(int(width), 1), max(int(height), 1)
    visible = max(height - bottom, height // 3)  # pixels left for the world
    aspect = width / visible
    # half the view's height at z = 0 must hold the world in the visible part
    half_visible = max((ymax - ymin) / 2, (xmax - xmin) / 2 / aspect) * MARGIN
    half_view = half_visible * height / visible
    distance = half_view / math.tan(fov / 2)
    centre_y = (ymin + ymax) / 2 - (half_view - half_visible)  # world centre in the visible part
    look_at = np.array([(xmin + xmax) / 2, centre_y, 0.0])
    return look_at + np.array([0.0, 0.0, distance]), look_at


def fit(camera: viser.CameraHandle, bounds: np.ndarray, width: int, height: int,
        bottom: int = 0) -> None:
    """Point ``camera`` straight down at ``bounds`` (position, then look_at, then up:
    setting the position moves look_at)."""
    position, look_at = camera_for(bounds, width, height, bottom=bottom)
    camera.position = tuple(position)
    camera.look_at = tuple(look_at)
    camera.up_direction = (0.0, 1.0, 0.0)
    camera.fov = CAMERA_FOV


class CanvasFit:
    """Fits one client's camera to the world on load, on resize and on a new world."""

    def __init__(self, client: viser.ClientHandle, bounds: np.ndarray) -> None:
        self._client = client
        self._bounds = np.asarray(bounds, float)
        self._size: tuple[int, int] | None = None
        self._narrow_seen = False
        self._lock = threading.Lock()
        self.fits = 0  # how often it fitted (what tests look at)
        client.camera.on_update(self._on_camera)

    @property
    def size(self) -> tuple[int, int] | None:
        return self._size

    def set_world(self, bounds: np.ndarray) -> None:
        with self._lock:
            self._bounds = np.asarray(bounds, float)
            size = self._size
        if size is not None:
            self._fit(size)

    def _on_camera(self, camera: viser.CameraHandle) -> None:
        size = (int(camera.image_width), int(camera.image_height))
        with self._lock:
            if size == self._size or min(size) <= 0:
                return
            self._size = size
            first_narrow = size[0] < NARROW and not self._narrow_seen
            self._narrow_seen |= size[0] < NARROW
        if first_narrow:
            self._client.gui.main_panel.minimize()
        self._fit(size)

    def _fit(self, size: tuple[int, int]) -> None:
        width, height = size
        fit(self._client.camera, self._bounds, width, height,
            BOTTOM_BAR if width < NARROW else 0)
        self.fits += 1


def fit_each(fits: Callable[[], list[CanvasFit]], bounds: np.ndarray) -> None:
    """A new world: refit every client's camera."""
    for canvas in fits():
        canvas.set_world(bounds)
