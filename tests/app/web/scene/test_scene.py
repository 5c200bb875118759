"""Scene geometry: the robot frame convention, polygon meshes, the camera, colours; which
regions light up, how scans look, the panel's HTML."""

from __future__ import annotations

import math

import numpy as np
import pytest
import viser.transforms as vtf

from app.web.panel.html import bits_html, legend_html, q_bars_html
from app.web.scene.overlays import (
    ACTION_COLOURS,
    DROPPED_COLOUR,
    LINEAR_CHANNEL,
    NOTHING_COLOUR,
    UNKNOWN_COLOUR,
    dashes,
    lit_regions,
    map_colours,
    ray_segments,
)
from app.web.scene.world_scene import (
    CAMERA_FOV,
    LANDMARK_COLOURS,
    grid_segments,
    landmark_colour,
    line_colour,
    outline_edges,
    polygon_mesh,
    robot_wxyz,
    top_down_camera,
)
from app.web.session.qmap import QMap
from sim.simulator import Observation


@pytest.mark.parametrize("theta", [0.0, 0.7, math.pi / 2, -2.5, math.pi])
def test_robot_frame_has_y_along_the_heading_and_x_to_the_right(theta: float) -> None:
    rotation = vtf.SO3(np.array(robot_wxyz(theta)))
    heading = rotation.apply(np.array([0.0, 1.0, 0.0]))
    right = rotation.apply(np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(heading, [math.cos(theta), math.sin(theta), 0.0], atol=1e-12)
    np.testing.assert_allclose(right, [math.sin(theta), -math.cos(theta), 0.0], atol=1e-12)


@pytest.mark.parametrize("order", [1, -1], ids=["counter-clockwise", "clockwise"])
def test_polygon_mesh_covers_a_concave_polygon_exactly_facing_up(order: int) -> None:
    l_shape = np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 3], [0, 3]], dtype=float)[::order]
    vertices, faces = polygon_mesh(l_shape, z=0.2)
    corners = vertices[faces][:, :, :2].astype(float)
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    ab, ac = b - a, c - a
    areas = (ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0]) / 2
    # every triangle counter-clockwise from above: the meshes are one-sided (side="front")
    # and seen from above, so a clockwise one would not be drawn
    assert np.all(areas > 0)
    assert areas.sum() == pytest.approx(4 + 2)
    assert np.all(vertices[:, 2] == np.float32(0.2))


def test_grid_lines_span_the_bounds_at_every_whole_metre() -> None:
    segments = grid_segments(np.array([-0.5, 0.0, 2.2, 1.0]), spacing=1.0, z=0.0)
    vertical = segments[segments[:, 0, 0] == segments[:, 1, 0]]
    horizontal = segments[segments[:, 0, 1] == segments[:, 1, 1]]
    assert sorted(vertical[:, 0, 0].tolist()) == [0.0, 1.0, 2.0]
    assert sorted(horizontal[:, 0, 1].tolist()) == [0.0, 1.0]
    np.testing.assert_allclose(vertical[:, :, 1], [[0.0, 1.0]] * 3)
    np.testing.assert_allclose(horizontal[:, :, 0], [[-0.5, 2.2]] * 2, rtol=1e-6)


def test_start_outlines_are_the_edges_of_each_closed_ring() -> None:
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    triangle = np.array([[2.0, 0.0], [3.0, 0.0], [2.0, 1.0]])
    segments = outline_edges([square, triangle], 0.1)
    assert segments.shape == (7, 2, 3) and segments.dtype == np.float32
    np.testing.assert_allclose(segments[3, :, :2], [[0.0, 1.0], [0.0, 0.0]])  # square closed
    np.testing.assert_allclose(segments[6, :, :2], [[2.0, 1.0], [2.0, 0.0]])  # triangle closed
    assert np.all(segments[:, :, 2] == np.float32(0.1))
    assert outline_edges([], 0.0).shape == (0, 2, 3)


def test_camera_sees_the_whole_world_in_a_square_view() -> None:
    bounds = np.array([0.0, 0.0, 14.0, 10.0])
    position, look_at = top_down_camera(bounds)
    np.testing.assert_allclose(look_at, [7.0, 5.0, 0.0])
    np.testing.assert_allclose(position[:2], [7.0, 5.0])
    half_visible = position[2] * math.tan(CAMERA_FOV / 2)
    assert half_visible >= 7.0  # the 14 m side fits, also across a square viewport


def test_line_colour_undoes_the_srgb_curve() -> None:
    assert line_colour((0, 0, 0)) == (0, 0, 0)
    assert line_colour((255, 255, 255)) == (255, 255, 255)
    assert line_colour((188, 188, 188))[0] == pytest.approx(128, abs=1)


# --- overlays and panels ----------------------------------------------------------------


def test_tau_prime_lights_both_regions_and_their_boundary() -> None:
    lit, edges = lit_regions("eq1", 0b1 | 1 << 6)  # tau'(R1) (R2 -> R1) and tau(R9)
    assert lit == {"R1", "R2", "R9"}
    assert edges == [0]
    lit, edges = lit_regions("split", 1 << 2)  # tau'(R3a): R3b -> R3a
    assert lit == {"R3a", "R3b"} and edges == [2]


def test_dropped_scans_are_dashed_and_empty_scans_grey() -> None:
    obs = Observation(
        landmarks=np.array([3, -1, -1]), lines_robot=np.zeros((0, 4)),
        lines_world=np.zeros((0, 4)), ray_ends=np.array([[1.0, 0.0], [0.0, 1.0], [-2.0, 0.0]]),
        ray_walls=np.array([5, -1, 7]), ray_dropped=np.array([False, False, True]),
    )
    rows, colours = ray_segments(np.zeros(2), obs)
    assert len(rows) == 1 + 1 + len(dashes(np.zeros(2), np.array([-2.0, 0.0]))) > 3
    assert tuple(colours[0]) == landmark_colour(3)
    assert tuple(colours[1]) == NOTHING_COLOUR
    assert {tuple(c) for c in colours[2:]} == {DROPPED_COLOUR}
    lengths = np.hypot(rows[2:, 2] - rows[2:, 0], rows[2:, 3] - rows[2:, 1])
    assert lengths.sum() < 2.0  # gaps between the dashes


def test_scans_without_drops_are_one_segment_each_in_their_colours() -> None:
    obs = Observation(
        landmarks=np.array([3, -1, 15]), lines_robot=np.zeros((0, 4)),
        lines_world=np.zeros((0, 4)), ray_ends=np.array([[1.0, 0.0], [0.0, 1.0], [-2.0, 0.5]]),
        ray_walls=np.array([5, -1, 7]), ray_dropped=np.array([False, False, False]),
    )
    rows, colours = ray_segments(np.array([0.5, 0.25]), obs)
    np.testing.assert_array_equal(rows, [[0.5, 0.25, 1.0, 0.0], [0.5, 0.25, 0.0, 1.0],
                                         [0.5, 0.25, -2.0, 0.5]])
    assert [tuple(c) for c in colours] == [landmark_colour(3), NOTHING_COLOUR,
                                           landmark_colour(15)]


def test_the_rays_linear_colour_table_is_line_colour() -> None:
    rng = np.random.default_rng(0)
    for srgb in [*LANDMARK_COLOURS, NOTHING_COLOUR, DROPPED_COLOUR,
                 *(tuple(int(v) for v in rng.integers(0, 256, 3)) for _ in range(50))]:
        assert tuple(int(v) for v in LINEAR_CHANNEL[np.array(srgb)]) == line_colour(srgb)


def test_bits_html_marks_exactly_the_set_bits() -> None:
    text = bits_html("eq1", 0b101, (3, -1))
    assert text.count('data-on="1"') == 2
    assert 'data-bit="0" data-on="1"' in text and 'data-bit="2" data-on="1"' in text
    assert "c = (3, -)" in text


def test_q_bars_highlight_the_greedy_action_and_show_grlpr_parts() -> None:
    fine, coarse = np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.6, 0.0])
    text = q_bars_html(fine, coarse, grlpr=True, action=0)
    assert 'data-action="1" data-greedy="1"' in text  # 0.4 = -0.2 + 0.6 is the largest
    assert "coarse" in text
    assert q_bars_html(fine, coarse, grlpr=False, action=None).count('data-greedy="1"') == 1


def test_q_map_colours_unknown_cells_grey() -> None:
    q_map = QMap(heading=0.0, cell=0.5, centres=np.zeros((3, 2)), greedy=np.array([0, 1, 2]),
                 max_q=np.array([0.5, -0.5, 0.0]), known=np.array([True, True, False]))
    actions = map_colours(q_map, "greedy action")
    assert tuple(actions[0]) == ACTION_COLOURS[0] and tuple(actions[2]) == UNKNOWN_COLOUR
    values = map_colours(q_map, "max Q")
    assert values[0, 2] > values[0, 0] and values[1, 0] > values[1, 2]  # blue +, red -


def test_the_legend_names_every_landmark() -> None:
    text = legend_html([0, 1, 12], num_actions=3)
    assert all(f"{m}</span>" in text for m in (0, 1, 12))
    assert "lost to sigma" in text and "nothing in range" in text
