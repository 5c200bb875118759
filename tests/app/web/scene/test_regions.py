"""The RLPR regions in the scene: four meshes (near and ring regions, each lit and dark) that
together draw every region once, in the colour psi_r gives it."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import shapely
import shapely.affinity
import viser

from app.web.scene.overlays import NEAR_OFF, NEAR_ON, RING_OFF, RING_ON, RegionsView, lit_regions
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


@pytest.mark.parametrize("variant", ["eq1", "split"])
@pytest.mark.parametrize(("box", "near_depth"), [(0.25, DEFAULT_NEAR_DEPTH), (0.25, 0.25),
                                                 (0.25, 0.75), (0.15, 0.4), (0.4, 0.3),
                                                 (0.05, 0.5)])
def test_region_labels_sit_in_their_regions_and_never_overlap_at_any_heading(
        scene: viser.SceneApi, variant: Variant, box: float, near_depth: float) -> None:
    """Screen-sized labels piled up into one blot when the world was seen from afar. Scene-
    sized, they zoom with their regions; viser draws them facing the camera while the
    regions turn with the robot, so in the robot's frame a label's box turns: at no heading
    may two boxes meet. Each label sits inside the part of its region that is drawn."""
    view = RegionsView(scene, variant, box_half_size=box, near_depth=near_depth)
    shapes = {r.name: shapely.Polygon(r.as_array()) for r in regions(variant, view.config)}
    near_area = shapely.union_all([shapes[n] for n in NEAR if n in shapes])
    labels = [n for n in view._nodes if isinstance(n, viser.LabelHandle)]
    assert sorted(label.text for label in labels) == sorted(shapes)
    for label in labels:
        assert label.font_size_mode == "scene"
        area = shapes[label.text] if label.text in NEAR else shapes[label.text] - near_area
        assert area.contains(shapely.Point(label.position[:2])), label.text
    for heading in np.linspace(0.0, np.pi, 13):
        boxes = []
        for label in labels:  # the background of viser 1.1.1's label, at the widest fonts
            size, (x, y) = label.font_scene_height, label.position[:2]
            half_w, half_h = size * (0.62 * len(label.text) + 0.3) / 2, size * 1.6 / 2
            boxes.append(shapely.affinity.rotate(
                shapely.box(x - half_w, y - half_h, x + half_w, y + half_h), heading,
                origin=(x, y), use_radians=True))
        assert not any(a.intersects(b) for i, a in enumerate(boxes) for b in boxes[i + 1:]), \
            heading


@pytest.mark.parametrize("variant", ["eq1", "split"])
def test_region_labels_keep_their_full_size_under_the_default_reading(
        scene: viser.SceneApi, variant: Variant) -> None:
    """7 and 9 pixels at the fit of office: smaller would not be legible there."""
    view = RegionsView(scene, variant, box_half_size=0.25, near_depth=DEFAULT_NEAR_DEPTH)
    sizes = {n.text: n.font_scene_height for n in view._nodes if isinstance(n, viser.LabelHandle)}
    assert sizes == {name: pytest.approx(0.14 if name in NEAR else 0.2) for name in sizes}
