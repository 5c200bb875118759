"""What the robot perceives and the teaching views, drawn over the world.

* :class:`PerceptionView`: the pieces the noisy line detection reports (dark, over the true
  walls) and the landmark scans, coloured by the landmark they report (grey: nothing in
  range; dashed: a scan lost to sigma).
* :class:`RegionsView`: the RLPR regions as translucent polygons under ``/robot`` (so in the
  robot frame), lit when their bit is on; tau' bits light the boundary between their two
  regions (red) and both regions.
* :class:`QMapView`: greedy action or max Q per grid cell for one heading.
* :class:`TraceView`: live eligibility traces as heat along the trail.

Every update sends only what changed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal

import numpy as np
import viser

from app.web.scene.nodes import set_props
from app.web.scene.world_scene import (
    LANDMARK_COLOURS,
    dashes,
    line_colour,
    polygon_mesh,
    segments_3d,
)
from app.web.session.qmap import QMap
from rlpr.regions import (
    NEAR,
    Region,
    RegionConfig,
    Variant,
    boundary_segments,
    regions,
    tau_prime_pairs,
)
from sim.simulator import Observation

_LINES_Z, _RAYS_Z, _RING_Z, _NEAR_Z, _EDGE_Z, _MAP_Z, _HEAT_Z = (
    0.045, 0.035, 0.014, 0.016, 0.018, 0.012, 0.04)
PIECE_COLOUR = (25, 25, 25)
NOTHING_COLOUR = (175, 175, 175)
DROPPED_COLOUR = (60, 60, 60)
DISPLAY_EXTENT = 1.6  # m: ring regions drawn cut here (they reach the 4 m line range)
_LABEL_HEIGHT = {True: 0.14, False: 0.2}
"""Greatest font size of a region's label in metres (near regions, ring regions). The labels
are scene-sized (viser's ``font_size_mode="scene"``): they zoom with their regions, so they
never pile up when the world is seen from afar (screen-sized ones did, into one unreadable
blot). At the fit of ``office`` in a 1024 x 700 window these are 7 and 9 pixels, what the
screen-sized ones were; :func:`label_places` makes labels smaller where they would overlap."""
_LABEL_SHAPE = (0.62, 0.3, 1.6)
"""A label's box for a font size h: (0.62 * characters + 0.3) h wide, 1.6 h high (viser
1.1.1's glyph advance, and its background: 1.2 line heights of 1.15-1.33 font sizes)."""
RING_OFF, RING_ON = ((150, 160, 185), 0.05), ((40, 110, 220), 0.22)
NEAR_OFF, NEAR_ON = ((246, 193, 119), 0.12), ((235, 120, 0), 0.6)
EDGE_OFF, EDGE_ON = (170, 170, 190), (210, 30, 30)
ACTION_COLOURS = ((46, 160, 67), (31, 119, 180), (255, 127, 14), (148, 103, 189), (140, 86, 75))
UNKNOWN_COLOUR = (215, 215, 215)
MapQuantity = Literal["greedy action", "max Q"]


_PALETTE = np.array(LANDMARK_COLOURS, np.uint8)
LINEAR_CHANNEL = np.array([line_colour((v, v, v))[0] for v in range(256)], np.uint8)
"""line_colour per channel, as a table: the rays' colours of a frame in one lookup."""


def ray_segments(origin: np.ndarray, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
    """Segments (n, 4) and their on-screen colours (n, 3) for the landmark scans: a scan
    that saw a landmark in its colour, one that saw none grey, a dropped one dashed."""
    ends = np.asarray(obs.ray_ends, float).reshape(-1, 2)
    seen = np.asarray(obs.landmarks).reshape(-1)
    dropped = np.asarray(obs.ray_dropped, bool).reshape(-1)
    colours = np.full((len(ends), 3), NOTHING_COLOUR, np.uint8)
    hit = seen >= 0
    colours[hit] = _PALETTE[seen[hit] % len(_PALETTE)]
    colours[dropped] = DROPPED_COLOUR
    if not dropped.any():  # every frame while sigma = 1: one segment per scan
        rows = np.empty((len(ends), 4))
        rows[:, :2] = origin
        rows[:, 2:] = ends
        return rows, colours
    parts = [dashes(origin, end) if gone else np.array([[*origin, *end]], float)
             for end, gone in zip(ends, dropped, strict=True)]
    counts = [len(part) for part in parts]
    return np.concatenate(parts).reshape(-1, 4), np.repeat(colours, counts, axis=0)


class PerceptionView:
    """Detected line pieces and the landmark scans (world frame)."""

    def __init__(self, scene: viser.SceneApi) -> None:
        empty = np.zeros((1, 2, 3), np.float32)
        self._pieces = scene.add_line_segments(
            "/live/perception/pieces", empty, line_colour(PIECE_COLOUR), thickness=0.035,
            visible=False)
        # per-segment colours from the start: a line node cannot switch kinds (nodes.set_props)
        self._rays = scene.add_line_segments(
            "/live/perception/rays", empty, np.zeros((1, 2, 3), np.uint8), thickness=0.04,
            visible=False)
        self.drawn_pieces = 0  # detected pieces in the last frame (what tests check)

    def show(self, pose: tuple[float, float, float], obs: Observation | None,
             lap: Callable[[str], None] = lambda _: None) -> None:
        """Draw ``obs`` seen from ``pose``; ``lap("pieces")``, ``lap("rays")`` after each part
        (app.web.scene.framecost)."""
        if obs is None:
            self._pieces.visible = self._rays.visible = False
            self.drawn_pieces = 0
            return
        self.drawn_pieces = len(obs.lines_world)
        if len(obs.lines_world):
            set_props(self._pieces, points=segments_3d(obs.lines_world, _LINES_Z))
        self._pieces.visible = bool(len(obs.lines_world))
        lap("pieces")
        rows, colours = ray_segments(np.asarray(pose[:2], float), obs)
        set_props(self._rays, points=segments_3d(rows, _RAYS_Z),
                  colors=np.repeat(LINEAR_CHANNEL[colours][:, None, :], 2, axis=1))
        if not self._rays.visible:
            self._rays.visible = True
        lap("rays")


def label_places(found: list[Region]) -> dict[str, tuple[tuple[float, float], float]]:
    """Where the label of each of ``found`` goes and its font size: ``{name: ((x, y), size)}``.

    A label sits at the point of its region farthest from the region's edges (a ring region's
    area being what the near regions drawn over it leave). viser's labels face the camera
    while the regions turn with the robot, so a label covers, over all headings, the disc
    its box sweeps (half its diagonal around its point); the sizes are the greatest up to
    :data:`_LABEL_HEIGHT` with no two such discs overlapping: no two labels overlap, at any
    heading, robot size, near depth and variant."""
    import shapely
    from shapely.ops import polylabel

    shapes = {r.name: (shapely.Polygon(r.as_array()), r.kind == "near") for r in found}
    near_area = shapely.union_all([shape for shape, near in shapes.values() if near])
    advance, padding, tall = _LABEL_SHAPE
    points, sizes, radius = {}, {}, {}  # radius: the swept disc's, per unit of font size
    for name, (shape, near) in shapes.items():
        area = shape if near else shape.difference(near_area)
        if area.geom_type == "MultiPolygon":  # the largest part holds the label
            area = max(area.geoms, key=lambda g: g.area)
        point = polylabel(area, tolerance=0.005)
        points[name] = np.array([point.x, point.y])
        sizes[name] = _LABEL_HEIGHT[near]
        radius[name] = math.hypot(advance * len(name) + padding, tall) / 2
    names = list(shapes)
    for _ in range(50):  # shrink each pair that overlaps to touching, until none does
        shrunk = False
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                gap = float(np.linalg.norm(points[a] - points[b]))
                reach = sizes[a] * radius[a] + sizes[b] * radius[b]
                if reach > gap * (1 + 1e-9):
                    sizes[a] *= gap / reach
                    sizes[b] *= gap / reach
                    shrunk = True
        if not shrunk:
            break
    return {name: ((float(points[name][0]), float(points[name][1])), float(sizes[name]))
            for name in names}


def display_region_config(box_half_size: float, near_depth: float) -> RegionConfig:
    """The regions as the scene draws them: the ring regions cut at :data:`DISPLAY_EXTENT`
    (or just beyond the near regions, when they reach further)."""
    return RegionConfig(box_half_size=box_half_size, near_depth=near_depth,
                        outer_extent=max(DISPLAY_EXTENT, box_half_size + near_depth + 0.2))


def lit_regions(variant: Variant, rlpr: int) -> tuple[set[str], list[int]]:
    """Regions lit by psi_r (near regions by tau, both regions of each tau' pair) and the
    tau' bits that are on (= boundaries to highlight)."""
    pairs = tau_prime_pairs(variant)
    edges = [k for k in range(len(pairs)) if rlpr >> k & 1]
    lit = {name for k in edges for name in pairs[k]}
    lit |= {name for j, name in enumerate(NEAR) if rlpr >> (len(pairs) + j) & 1}
    return lit, edges


class RegionsView:
    """R1..R13 (or the split variant) under ``/robot``, lit by the current psi_r.

    The regions are drawn as four meshes, not one each: the near regions and the ring
    regions, each split into the lit and the dark ones (their colour and opacity), and a
    change of psi_r moves regions between the lit and the dark mesh of their kind. In
    software WebGL a draw call costs 0.1-0.4 ms whatever it covers, and 13 regions were 13 of
    the scene's 35 (docs/web.md, "What a frame costs in the browser"). The regions do not
    overlap within a kind, so one mesh draws the same picture as its regions one by one.
    """

    def __init__(self, scene: viser.SceneApi, variant: Variant, box_half_size: float,
                 near_depth: float) -> None:
        self._scene = scene
        self._config = display_region_config(box_half_size, near_depth)
        self._nodes: list[viser.SceneNodeHandle] = []
        self._shapes: dict[str, np.ndarray] = {}  # per region: its triangles' vertices
        self._kinds: dict[bool, tuple[str, ...]] = {}  # near? -> the regions of that kind
        self._groups: dict[tuple[bool, bool], viser.MeshHandle] = {}  # (near, lit) -> mesh
        self._members: dict[tuple[bool, bool], tuple[str, ...]] = {}  # what each one draws
        self._cache: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray]] = {}
        self._lit: set[str] | None = None
        self._shown: tuple[Variant, int] | None = None  # what the last show() drew
        self._edges_on: list[int] | None = None
        self.visible = True
        self.labels = True
        self.variant: Variant = variant
        self._build(variant)

    def _build(self, variant: Variant) -> None:
        for node in [*self._nodes, *self._groups.values()]:
            node.remove()
        self._nodes, self._shapes, self._groups, self._members = [], {}, {}, {}
        self._cache = {}
        self._lit, self._edges_on = None, None
        self.variant = variant
        found = regions(variant, self._config)
        for region in found:
            near = region.kind == "near"
            self._shapes[region.name], _ = polygon_mesh(region.as_array(),
                                                        _NEAR_Z if near else _RING_Z)
        for name, ((x, y), height) in label_places(found).items():
            self._nodes.append(self._scene.add_label(
                f"/live/robot/rlpr/label/{name}", name, position=(x, y, 0.06),
                font_size_mode="scene", font_scene_height=height, anchor="center-center",
                visible=self.visible and self.labels))
        for near in (False, True):
            names = self._kinds[near] = tuple(n for n in self._shapes if (n in NEAR) is near)
            for lit in (False, True):
                colour, opacity = ((NEAR_ON if lit else NEAR_OFF) if near
                                   else (RING_ON if lit else RING_OFF))
                members = () if lit else names
                vertices, faces = self._mesh_of(members or names[:1])  # viser needs a mesh
                self._groups[near, lit] = self._scene.add_mesh_simple(
                    f"/live/robot/rlpr/{'near' if near else 'ring'}_{'lit' if lit else 'dark'}",
                    vertices, faces, color=colour, opacity=opacity, side="front",
                    cast_shadow=False, receive_shadow=False,
                    visible=self.visible and bool(members))
                self._members[near, lit] = members
        self._edges = boundary_segments(variant, self._config)
        self._nodes.append(self._scene.add_line_segments(
            "/live/robot/rlpr/edges", segments_3d(self._edges, _EDGE_Z), line_colour(EDGE_OFF),
            thickness=0.012, visible=self.visible))
        self._edge_lit = self._scene.add_line_segments(
            "/live/robot/rlpr/edges_on", segments_3d(self._edges[:1], _EDGE_Z + 0.002),
            line_colour(EDGE_ON), thickness=0.05, visible=False)
        self._nodes.append(self._edge_lit)

    def _mesh_of(self, names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Vertices and faces of one mesh drawing ``names``, kept: psi_r values come back."""
        mesh = self._cache.get(names)
        if mesh is None:
            vertices = np.concatenate([self._shapes[name] for name in names])
            mesh = self._cache[names] = (
                vertices, np.arange(len(vertices), dtype=np.uint32).reshape(-1, 3))
        return mesh

    def set_visible(self, visible: bool, labels: bool) -> None:
        if (visible, labels) == (self.visible, self.labels):
            return
        self.visible, self.labels = visible, labels
        for node in self._nodes:
            is_label = isinstance(node, viser.LabelHandle)
            node.visible = visible and (labels or not is_label)
        for key, mesh in self._groups.items():
            mesh.visible = visible and bool(self._members[key])
        self._edges_on = None  # redo the lit edges
        self._shown = None

    def show(self, variant: Variant, rlpr: int) -> None:
        if (variant, rlpr) == self._shown:
            return  # most frames: the same psi_r as the last one
        if variant != self.variant:
            self._build(variant)
        lit, edges = lit_regions(variant, rlpr)
        if lit != self._lit:
            for (near, on), mesh in self._groups.items():
                members = tuple(n for n in self._kinds[near] if (n in lit) is on)
                if members == self._members[near, on]:
                    continue
                if members:
                    vertices, faces = self._mesh_of(members)
                    set_props(mesh, vertices=vertices, faces=faces)
                if bool(members) != bool(self._members[near, on]) and self.visible:
                    mesh.visible = bool(members)  # viser's setter: only when it changes
                self._members[near, on] = members
            self._lit = lit
        if edges != self._edges_on:
            if edges and self.visible:
                set_props(self._edge_lit, points=segments_3d(self._edges[edges], _EDGE_Z + 0.002))
            self._edge_lit.visible = bool(edges) and self.visible
            self._edges_on = edges
        self._shown = (variant, rlpr)

    @property
    def lit(self) -> set[str]:
        return set(self._lit or ())

    def drawn(self) -> dict[str, tuple[str, ...]]:
        """Which regions each of the four meshes draws, by the mesh's node name."""
        return {self._groups[key].name: members for key, members in self._members.items()}

    @property
    def config(self) -> RegionConfig:
        """The regions as drawn (ring regions cut at the display extent)."""
        return self._config

    def set_near_depth(self, near_depth: float) -> None:
        """Draw the near regions R9..R13 ``near_depth`` deep (another reading's)."""
        if near_depth == self._config.near_depth:
            return
        self._config = display_region_config(self._config.box_half_size, near_depth)
        self._build(self.variant)
        self._shown = None


def map_colours(q_map: QMap, quantity: MapQuantity) -> np.ndarray:
    """(n, 3) uint8 colour per cell: the greedy action's colour, or blue (+) / red (-) max Q."""
    colours = np.empty((len(q_map.centres), 3), np.uint8)
    if quantity == "greedy action":
        palette = np.asarray(ACTION_COLOURS, np.uint8)
        colours[:] = palette[np.clip(q_map.greedy, 0, len(palette) - 1)]
    else:
        scale = max(float(np.abs(q_map.max_q).max(initial=0.0)), 1e-9)
        t = np.clip(q_map.max_q / scale, -1.0, 1.0)[:, None]
        white = np.array([245.0, 245.0, 245.0])
        blue, red = np.array([33.0, 102.0, 172.0]), np.array([178.0, 24.0, 43.0])
        colours[:] = np.where(t >= 0, white + t * (blue - white), white - t * (red - white))
    colours[~q_map.known] = UNKNOWN_COLOUR
    return colours


class QMapView:
    """Coloured squares, one per grid cell (one batched mesh)."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self._scene = scene
        self._node: viser.BatchedMeshHandle | None = None
        self._map: QMap | None = None
        self.quantity: MapQuantity = "greedy action"

    def show(self, q_map: QMap | None, on: bool, quantity: MapQuantity) -> None:
        if not on:
            if self._node is not None:
                self._node.remove()
                self._node, self._map = None, None
            return
        if q_map is None and quantity == self.quantity:
            return
        self.quantity = quantity
        q_map = q_map or self._map
        if q_map is None or not len(q_map.centres):
            return
        if self._node is not None:
            self._node.remove()
        half = q_map.cell * 0.46
        square = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0],
                           [-half, half, 0]], np.float32)
        positions = np.column_stack([q_map.centres, np.full(len(q_map.centres), _MAP_Z)])
        self._node = self._scene.add_batched_meshes_simple(
            "/live/teaching/q_map", square, np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
            batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (len(positions), 1)),
            batched_positions=positions.astype(np.float32),
            batched_colors=map_colours(q_map, quantity), opacity=0.55, side="front",
            cast_shadow=False, receive_shadow=False, lod="off")
        self._map = q_map


def heat_colours(values: np.ndarray) -> np.ndarray:
    """Yellow (small trace) to red (trace 1) per value."""
    t = np.clip(values, 0.0, 1.0)[:, None]
    low, high = np.array([255.0, 220.0, 60.0]), np.array([200.0, 20.0, 20.0])
    return (low + t * (high - low)).astype(np.uint8)


class TraceView:
    """Live eligibility traces as dots on the trail (where the traced action was chosen)."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self._cloud = scene.add_point_cloud(
            "/live/teaching/traces", np.zeros((1, 3), np.float32), (255, 0, 0), point_size=0.14,
            point_shape="circle", visible=False)

    def show(self, heat: np.ndarray | None) -> None:
        if heat is None or not len(heat):
            self._cloud.visible = False
            return
        points = np.column_stack([heat[:, :2], np.full(len(heat), _HEAT_Z)]).astype(np.float32)
        set_props(self._cloud, points=points, colors=heat_colours(heat[:, 2]))
        self._cloud.visible = True
