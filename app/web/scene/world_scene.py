"""The top-down scene of one world: grid, start regions, goal, walls, the robot, its trail.

Scene tree: everything of the session is under :data:`LIVE_ROOT` (``/live``), so that one
message hides it (the world editor does, for its tab, while it draws a draft). Under it,
``world/...`` is static; ``robot`` is a frame whose local axes are the robot frame of
docs/architecture.md (+y along the heading, +x to the robot's right), so everything drawn in
robot coordinates (rays, RLPR regions) is a child of ``/live/robot``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import shapely
import viser

from app.web.scene.nodes import set_pose, set_props
from app.web.session.world_view import WorldView

CAMERA_FOV = math.radians(30.0)
LIVE_ROOT = "/live"
"""The frame every node of a session's scene sits under (the world editor's are under
``/editor``)."""
_ASSUMED_ASPECT = 1.0  # width / height of the 3D view left of the docked control panel
_WALL_Z, _GOAL_Z, _START_Z, _TRAIL_Z, _ROBOT_Z = 0.03, 0.01, 0.005, 0.02, 0.05

# Saturated, mutually distinct on white (Okabe-Ito and Tol's bright/vibrant, darkened
# yellows); cycled by landmark id.
LANDMARK_COLOURS: tuple[tuple[int, int, int], ...] = (
    (230, 159, 0), (0, 114, 178), (0, 158, 115), (213, 94, 0), (204, 121, 167),
    (86, 180, 233), (180, 160, 0), (170, 51, 119), (34, 136, 51), (238, 51, 119),
    (0, 153, 136), (120, 80, 200), (204, 51, 17),
)
NO_LANDMARK_COLOUR = (90, 90, 90)
GOAL_COLOUR = (40, 180, 60)
START_COLOUR = (120, 160, 230)
GRID_COLOUR = (222, 222, 222)
GRID_SPACING = 1.0  # metres
ROBOT_COLOUR = (60, 70, 90)
HEADING_COLOUR = (230, 40, 40)
TRAIL_COLOUR = (120, 120, 200)
DASH, GAP = 0.12, 0.10  # m, dashed scene lines (scans lost to sigma)
TRAIL_CHUNK = 100  # steps: the trail's old part is sent again once per this many steps


def landmark_colour(landmark: int) -> tuple[int, int, int]:
    if landmark < 0:
        return NO_LANDMARK_COLOUR
    return LANDMARK_COLOURS[landmark % len(LANDMARK_COLOURS)]


@functools.cache  # a handful of palette colours, asked for every frame (rays)
def line_colour(srgb: tuple[int, int, int]) -> tuple[int, int, int]:
    """The value to give viser's line segments so they show ``srgb`` on screen (viser
    treats line colours as linear and brightens them by the sRGB transfer curve)."""

    def channel(value: int) -> int:
        c = value / 255
        linear = c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4
        return round(linear * 255)

    r, g, b = srgb
    return channel(r), channel(g), channel(b)


def robot_wxyz(theta: float) -> tuple[float, float, float, float]:
    """Quaternion turning the robot frame (+y = heading) to world heading ``theta``."""
    half = (theta - math.pi / 2) / 2
    return (math.cos(half), 0.0, 0.0, math.sin(half))


def polygon_mesh(polygon: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (3 per triangle, float32) and faces of a simple polygon, at height ``z``; every
    triangle counter-clockwise seen from above, so that a one-sided material (``side="front"``)
    shows it to the camera. A translucent two-sided mesh costs three.js two draws (back
    faces, then front faces), and in software WebGL a draw costs 0.1-0.4 ms whatever it covers
    (docs/web.md, "What a frame costs in the browser")."""
    triangles = shapely.constrained_delaunay_triangles(shapely.Polygon(polygon))
    corners = np.array([np.asarray(t.exterior.coords)[:3] for t in shapely.get_parts(triangles)],
                       dtype=np.float64).reshape(-1, 3, 2)
    ab, ac = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    clockwise = ab[:, 0] * ac[:, 1] < ab[:, 1] * ac[:, 0]
    corners[clockwise] = corners[clockwise][:, ::-1]
    flat = corners.reshape(-1, 2)
    vertices = np.column_stack([flat, np.full(len(flat), z)]).astype(np.float32)
    faces = np.arange(len(flat), dtype=np.uint32).reshape(-1, 3)
    return vertices, faces


def top_down_camera(bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Camera position and look-at point showing the whole world from above."""
    xmin, ymin, xmax, ymax = bounds
    centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2, 0.0])
    half_extent = max((ymax - ymin) / 2, (xmax - xmin) / 2 / _ASSUMED_ASPECT) * 1.12
    height = half_extent / math.tan(CAMERA_FOV / 2)
    return centre + np.array([0.0, 0.0, height]), centre


def configure_viewer(server: viser.ViserServer, bounds: np.ndarray) -> None:
    """Camera, lights and theme shared by every client.

    No shadows and no environment map: the scene is flat, the map only washes out the
    translucent regions, and software WebGL (SwiftShader, the browser tests) renders it slowly.
    """
    configure_viewer_camera(server, bounds)
    server.scene.configure_default_lights(cast_shadow=False)
    server.scene.configure_environment_map(None)
    server.gui.configure_theme(
        control_width="medium", show_share_button=False, show_logo=False,
        brand_color=(40, 90, 160),
    )
    server.gui.main_panel.dock_right()


def configure_viewer_camera(server: viser.ViserServer, bounds: np.ndarray) -> None:
    """The camera new clients start with: straight down at ``bounds``."""
    position, look_at = top_down_camera(bounds)
    camera = server.initial_camera
    camera.position = tuple(position)
    camera.look_at = tuple(look_at)
    camera.up = (0.0, 1.0, 0.0)
    camera.fov = CAMERA_FOV


def fit_camera(camera: viser.CameraHandle, bounds: np.ndarray) -> None:
    """Point one client's camera straight down at ``bounds`` (position, then look_at, then up:
    setting the position moves look_at)."""
    position, look_at = top_down_camera(bounds)
    camera.position = tuple(position)
    camera.look_at = tuple(look_at)
    camera.up_direction = (0.0, 1.0, 0.0)
    camera.fov = CAMERA_FOV


@dataclass(frozen=True)
class RobotPose:
    x: float
    y: float
    theta: float


class WorldScene:
    """Draws one world on a scene (``server.scene`` or one client's ``client.scene``):
    grid, start regions, goal, walls by landmark, the robot frame and the episode's trail."""

    def __init__(self, scene: viser.SceneApi, world: WorldView, robot_radius: float) -> None:
        self._scene = scene
        self._world_nodes: list[viser.SceneNodeHandle] = []
        self.world = world
        self.root = scene.add_frame(LIVE_ROOT, show_axes=False)  # before its children
        self._draw_world(world)
        self.robot = scene.add_frame("/live/robot", show_axes=False)
        self.body = scene.add_cylinder(  # draggable (app.web.teaching.explore)
            "/live/robot/body", radius=robot_radius, height=0.04, color=ROBOT_COLOUR,
            position=(0.0, 0.0, _ROBOT_Z),  # viser's cylinder axis is z already
            cast_shadow=False, receive_shadow=False,
        )
        tip_z = _ROBOT_Z + 0.03
        heading = np.array([[[0.0, 0.0, tip_z], [0.0, robot_radius * 1.3, tip_z]]])
        scene.add_line_segments(
            "/live/robot/heading", heading.astype(np.float32), line_colour(HEADING_COLOUR),
            thickness=0.06,
        )
        self._trail = TrailView(scene)

    def set_world(self, world: WorldView) -> None:
        """Replace the drawing of the world (the robot and trail stay)."""
        if world is self.world:
            return
        for node in self._world_nodes:
            node.remove()
        self._world_nodes = []
        self.world = world
        self._draw_world(world)

    def _draw_world(self, world: WorldView) -> None:
        arrays = world.arrays
        add = self._world_nodes.append
        # Hairlines, not viser's grid shader or filled start areas: in software WebGL (no GPU,
        # as in the browser tests) a frame's cost grows with the pixels drawn, and a layer over
        # the whole world costs milliseconds per frame (docs/web.md, "What a frame costs").
        grid = grid_segments(arrays.bounds, spacing=GRID_SPACING, z=0.0)
        if len(grid):
            add(self._scene.add_line_segments(
                "/live/world/grid", grid, line_colour(GRID_COLOUR), thickness=1.0,
                thickness_units="screen"))
        starts = outline_edges(world.start_regions, _START_Z)
        if len(starts):
            add(self._scene.add_line_segments(
                "/live/world/starts", starts, line_colour(START_COLOUR), thickness=1.5,
                thickness_units="screen"))
        vertices, faces = polygon_mesh(arrays.goal, _GOAL_Z)
        add(self._scene.add_mesh_simple(
            "/live/world/goal", vertices, faces, color=GOAL_COLOUR, opacity=0.45, side="front",
            cast_shadow=False, receive_shadow=False,
        ))
        points = np.zeros((len(arrays.walls), 2, 3), dtype=np.float32)
        points[:, 0, :2] = arrays.walls[:, :2]
        points[:, 1, :2] = arrays.walls[:, 2:]
        points[:, :, 2] = _WALL_Z
        colours = np.array(
            [line_colour(landmark_colour(int(m))) for m in arrays.landmarks], dtype=np.uint8
        )
        add(self._scene.add_line_segments(
            "/live/world/walls", points, np.repeat(colours[:, None, :], 2, axis=1), thickness=0.12
        ))

    def show(self, pose: RobotPose, trail: np.ndarray) -> None:
        """Move the robot; ``trail`` (k, 2) is the episode's path so far."""
        self.show_robot(pose)
        self.show_trail(trail)

    def show_robot(self, pose: RobotPose) -> None:
        set_pose(self.robot, (pose.x, pose.y, 0.0), robot_wxyz(pose.theta))

    def show_trail(self, trail: np.ndarray, start: int = 0, episode: int | None = None) -> None:
        """``trail`` (k, 2) is the episode's path so far, from its point ``start`` on."""
        self._trail.show(trail, start, episode)


class TrailView:
    """The episode's path in two line nodes, so a frame sends only what changed: ``/trail``,
    the points up to the last multiple of :data:`TRAIL_CHUNK` steps (sent again only when that
    boundary moves: every ``TRAIL_CHUNK`` steps, or a new episode), and ``/trail_recent``, the
    rest (at most ``TRAIL_CHUNK`` segments a frame). Before, every frame sent the whole path
    (up to 2,000 segments, 48 kB)."""

    def __init__(self, scene: viser.SceneApi) -> None:
        empty = np.zeros((1, 2, 3), np.float32)
        colour = line_colour(TRAIL_COLOUR)
        self._old = scene.add_line_segments("/live/trail", empty, colour, thickness=0.03,
                                            visible=False)
        self._recent = scene.add_line_segments("/live/trail_recent", empty, colour, thickness=0.03,
                                               visible=False)
        self._old_key: tuple[int | None, int] | None = None

    def show(self, trail: np.ndarray, start: int, episode: int | None) -> None:
        end = start + len(trail) - 1  # the episode's index of the last point
        boundary = max(start, end - end % TRAIL_CHUNK) if episode is not None else start
        split = boundary - start
        if (episode, boundary) != self._old_key:
            _set_segments(self._old, trail_segments(trail[: split + 1], _TRAIL_Z))
            self._old_key = (episode, boundary)
        _set_segments(self._recent, trail_segments(trail[split:], _TRAIL_Z))


def _set_segments(node: viser.LineSegmentsHandle, segments: np.ndarray) -> None:
    if len(segments):
        set_props(node, points=segments)
    if node.visible != bool(len(segments)):
        node.visible = bool(len(segments))


def grid_segments(bounds: np.ndarray, *, spacing: float, z: float) -> np.ndarray:
    """(n, 2, 3) float32 segments of the lines at every multiple of ``spacing`` metres that
    cross ``bounds`` (xmin, ymin, xmax, ymax), spanning it."""
    xmin, ymin, xmax, ymax = (float(v) for v in bounds)

    def multiples(low: float, high: float) -> np.ndarray:
        first, last = math.ceil(low / spacing - 1e-9), math.floor(high / spacing + 1e-9)
        return spacing * np.arange(first, last + 1, dtype=float)

    xs, ys = multiples(xmin, xmax), multiples(ymin, ymax)
    segments = np.zeros((len(xs) + len(ys), 2, 3), np.float32)
    segments[: len(xs), :, 0] = xs[:, None]
    segments[: len(xs), 0, 1], segments[: len(xs), 1, 1] = ymin, ymax
    segments[len(xs):, :, 1] = ys[:, None]
    segments[len(xs):, 0, 0], segments[len(xs):, 1, 0] = xmin, xmax
    segments[:, :, 2] = z
    return segments


def segments_3d(rows: np.ndarray, z: float) -> np.ndarray:
    """(n, 4) rows (x0, y0, x1, y1) as (n, 2, 3) float32 line-segment points at height z."""
    points = np.zeros((len(rows), 2, 3), np.float32)
    points[:, 0, :2] = rows[:, :2]
    points[:, 1, :2] = rows[:, 2:4]
    points[:, :, 2] = z
    return points


def dashes(start: np.ndarray, end: np.ndarray, dash: float = DASH,
           gap: float = GAP) -> np.ndarray:
    """(k, 4) dash segments along start -> end (``dash`` long, ``gap`` apart, metres)."""
    length = float(np.hypot(*(end - start)))
    if length == 0:
        return np.zeros((0, 4))
    direction = (end - start) / length
    begins = np.arange(0.0, length, dash + gap)
    ends = np.minimum(begins + dash, length)
    return np.column_stack([start + begins[:, None] * direction, start + ends[:, None] * direction])


def outline_edges(polygons: tuple[np.ndarray, ...] | list[np.ndarray], z: float) -> np.ndarray:
    """(n, 2, 3) float32 edges of the closed outlines of ``polygons`` ((k, 2) each).

    Solid, not dashed: software WebGL pays per line piece, and the office's start areas as
    dashes were 150 pieces and ~4 ms of a 30 ms frame, as edges 16 and under 1 ms (docs/web.md,
    "What a frame costs in the browser")."""
    return segments_3d(ring_rows(polygons), z)


def ring_rows(rings: Iterable[np.ndarray]) -> np.ndarray:
    """(k, 4) rows (x0, y0, x1, y1) along the closed ``rings`` ((n, 2) each), each ring's
    closing edge included."""
    arrays = [np.asarray(ring, float) for ring in rings]
    rows = [np.column_stack([ring, np.roll(ring, -1, axis=0)]) for ring in arrays if len(ring)]
    return np.concatenate(rows) if rows else np.zeros((0, 4))


def trail_segments(trail: np.ndarray, z: float) -> np.ndarray:
    """(k - 1, 2, 3) float32 segments joining consecutive points of a (k, 2) path."""
    if len(trail) < 2:
        return np.zeros((0, 2, 3), np.float32)
    segments = np.zeros((len(trail) - 1, 2, 3), dtype=np.float32)
    segments[:, 0, :2] = trail[:-1]
    segments[:, 1, :2] = trail[1:]
    segments[:, :, 2] = z
    return segments
