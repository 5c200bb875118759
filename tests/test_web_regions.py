"""The RLPR regions in the scene: four meshes (near and ring regions, each lit and dark) that
together draw every region once, in the colour psi_r gives it."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import shapely
import viser

from app.web.overlays import NEAR_OFF, NEAR_ON, RING_OFF, RING_ON, RegionsView, lit_regions
from rlpr.regions import DEFAULT_NEAR_DEPTH, NEAR, Variant, num_bits, regions


@pytest.fixture
def scene() -> Iterator[viser.SceneApi]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server.scene
    server.stop()


def _area(vertices: np.ndarray) -> float:
    corners = vertices.reshape(-1, 3, 3)[:, :, :2].astype(float)
    ab, ac = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    return float((ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0]).sum() / 2)


@pytest.mark.parametrize("variant", ["eq1", "split"])
def test_every_region_is_drawn_once_in_the_colour_psi_r_gives_it(
        scene: viser.SceneApi, variant: Variant) -> None:
    view = RegionsView(scene, variant, box_half_size=0.25, near_depth=DEFAULT_NEAR_DEPTH)
    areas = {r.name: shapely.Polygon(r.as_array()).area for r in regions(variant, view.config)}
    rng = np.random.default_rng(5)
    codes = [0, (1 << num_bits(variant)) - 1, *rng.integers(0, 1 << num_bits(variant), 12)]
    for rlpr in codes:
        view.show(variant, int(rlpr))
        lit, _ = lit_regions(variant, int(rlpr))
        drawn = view.drawn()
        assert len(drawn) == 4  # four draw calls, however many regions
        assert sorted(n for members in drawn.values() for n in members) == sorted(areas)
        for (near, on), mesh in view._groups.items():
            members = drawn[mesh.name]
            assert all((n in NEAR) is near and (n in lit) is on for n in members), mesh.name
            assert mesh.visible is bool(members)
            if members:
                assert _area(mesh.vertices) == pytest.approx(sum(areas[n] for n in members))
            colour, opacity = (NEAR_ON if on else NEAR_OFF) if near else (RING_ON if on
                                                                          else RING_OFF)
            assert tuple(mesh.color) == colour and mesh.opacity == pytest.approx(opacity)
    view.set_visible(False, labels=True)
    assert not any(mesh.visible for mesh in view._groups.values())
    view.set_visible(True, labels=True)
    assert [mesh.visible for mesh in view._groups.values()] == [
        bool(members) for members in view.drawn().values()]
