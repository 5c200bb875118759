"""Scene geometry: the robot frame convention, polygon meshes, the camera, colours."""

from __future__ import annotations

import math

import numpy as np
import pytest
import viser.transforms as vtf

from app.web.scene import CAMERA_FOV, line_colour, polygon_mesh, robot_wxyz, top_down_camera


@pytest.mark.parametrize("theta", [0.0, 0.7, math.pi / 2, -2.5, math.pi])
def test_robot_frame_has_y_along_the_heading_and_x_to_the_right(theta: float) -> None:
    rotation = vtf.SO3(np.array(robot_wxyz(theta)))
    heading = rotation.apply(np.array([0.0, 1.0, 0.0]))
    right = rotation.apply(np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(heading, [math.cos(theta), math.sin(theta), 0.0], atol=1e-12)
    np.testing.assert_allclose(right, [math.sin(theta), -math.cos(theta), 0.0], atol=1e-12)


def test_polygon_mesh_covers_a_concave_polygon_exactly() -> None:
    l_shape = np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 3], [0, 3]], dtype=float)
    vertices, faces = polygon_mesh(l_shape, z=0.2)
    corners = vertices[faces][:, :, :2].astype(float)
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    ab, ac = b - a, c - a
    areas = np.abs(ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0]) / 2
    assert areas.sum() == pytest.approx(4 + 2)
    assert np.all(vertices[:, 2] == np.float32(0.2))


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
