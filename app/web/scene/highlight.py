"""The scene side of "Explain bit": the region(s) of a bit outlined, the pieces that set it.

``/robot/explore/outline`` (robot frame, follows the robot) outlines the regions;
``/explore/pieces`` (world frame) redraws the detected pieces that set the bit, thick, over
the thin dark ones of the perception view. Both in magenta, a colour nothing else uses.
"""

from __future__ import annotations

import numpy as np
import viser

from app.web.scene.explain import bit_regions
from app.web.scene.world_scene import line_colour, ring_rows, segments_3d
from rlpr.regions import RegionConfig, Variant, regions

HIGHLIGHT_COLOUR = (255, 0, 255)
_OUTLINE_Z, _PIECES_Z = 0.022, 0.05


def outline_rows(variant: Variant, names: tuple[str, ...], config: RegionConfig) -> np.ndarray:
    """(k, 4) robot-frame segments along the outlines of the regions ``names``."""
    return ring_rows(region.as_array() for region in regions(variant, config)
                     if region.name in names)


class BitHighlight:
    """What is highlighted: nothing, the regions of a bit and its pieces, or a region."""

    def __init__(self, scene: viser.SceneApi) -> None:
        empty = np.zeros((1, 2, 3), np.float32)
        colour = line_colour(HIGHLIGHT_COLOUR)
        self._outline = scene.add_line_segments(
            "/live/robot/explore/outline", empty, colour, thickness=0.05, visible=False)
        self._pieces = scene.add_line_segments(
            "/live/explore/pieces", empty, colour, thickness=0.12, visible=False)
        self._regions: tuple[str, ...] = ()
        self._key: tuple[object, ...] = ()
        self.pieces = 0  # pieces drawn now (what tests look at)

    @property
    def regions(self) -> tuple[str, ...]:
        """The regions outlined now."""
        return self._regions

    def show_bit(self, variant: Variant, bit: int, config: RegionConfig,
                 pieces_world: np.ndarray) -> None:
        self.show_regions(variant, bit_regions(variant, bit), config)
        self.pieces = len(pieces_world)
        if len(pieces_world):
            self._pieces.points = segments_3d(np.asarray(pieces_world), _PIECES_Z)
        self._pieces.visible = bool(len(pieces_world))

    def show_regions(self, variant: Variant, names: tuple[str, ...],
                     config: RegionConfig) -> None:
        """Outline ``names`` (sent only when the outline changes)."""
        key = (variant, names, config)
        if key != self._key:
            rows = outline_rows(variant, names, config)
            if len(rows):
                self._outline.points = segments_3d(rows, _OUTLINE_Z)
            self._outline.visible = bool(len(rows))
            self._key, self._regions = key, names

    def hide_pieces(self) -> None:
        if self.pieces:
            self._pieces.visible = False
            self.pieces = 0

    def clear(self) -> None:
        if self._key or self.pieces:
            self._outline.visible = False
            self._pieces.visible = False
            self._key, self._regions, self.pieces = (), (), 0

    def remove(self) -> None:
        self._outline.remove()
        self._pieces.remove()
