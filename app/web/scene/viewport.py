"""Keep each browser's camera fitted to the world, whatever the size of its canvas.

Every client reports its canvas size with its camera (``client.camera.image_width`` and
``image_height``); when the size changes (the page loads, the window or the phone turns, the
panel is docked or undocked) the camera is fitted again: straight down, the whole world in
view, centred. A portrait canvas is a phone or a tablet held upright: on a phone viser shows
the panel as a sheet over the lower part of the view (below 576 CSS pixels of width; it
covers up to about 60 % of the height), so there the world is fitted into the top
:data:`PORTRAIT_TOP` of the canvas, above the sheet. (The size comes in device pixels,
without the pixel ratio, so the canvas's shape is what can be told apart, not its CSS
width.) A person's own zoom or orbit keeps the size, so it is left alone.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable

import numpy as np
import viser

from app.web.scene.world_scene import CAMERA_FOV

PORTRAIT = 0.8
"""A canvas narrower than this times its height counts as portrait (phone-like)."""
PORTRAIT_TOP = 0.4
"""Share of a portrait canvas's height (from the top) the world is fitted into."""
MARGIN = 1.08
"""The world's half extent is fitted with this much room around it."""


def camera_for(bounds: np.ndarray, width: int, height: int, *, bottom: int = 0,
               fov: float = CAMERA_FOV) -> tuple[np.ndarray, np.ndarray]:
    """Camera position and look-at point showing ``bounds`` (xmin, ymin, xmax, ymax) from
    above in a ``width`` x ``height`` canvas whose lowest ``bottom`` pixels are covered."""
    xmin, ymin, xmax, ymax = (float(v) for v in bounds)
    width, height = max(int(width), 1), max(int(height), 1)
    visible = max(height - bottom, height // 4)  # pixels left for the world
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
        self._lock = threading.Lock()
        self.fits = 0  # how often it fitted (what tests look at)
        client.camera.on_update(self._on_camera)
        # the camera message that connected the client carried its canvas size already, and
        # a page that neither resizes nor moves sends no other: fit to it now (a phone's page
        # kept viser's default view, the world half under the panel's sheet)
        self._on_camera(client.camera)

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
        self._fit(size)

    def _fit(self, size: tuple[int, int]) -> None:
        width, height = size
        portrait = width < PORTRAIT * height
        fit(self._client.camera, self._bounds, width, height,
            round((1 - PORTRAIT_TOP) * height) if portrait else 0)
        self.fits += 1


def fit_each(fits: Callable[[], list[CanvasFit]], bounds: np.ndarray) -> None:
    """A new world: refit every client's camera."""
    for canvas in fits():
        canvas.set_world(bounds)
