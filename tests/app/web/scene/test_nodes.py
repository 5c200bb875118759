"""app.web.scene.nodes: the per-frame updates agree with viser's own setters."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import msgspec
import numpy as np
import pytest
import viser
import zstandard
from viser import _messages
from websockets.sync.client import connect

from app.web.scene.nodes import set_pose, set_props


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server
    server.stop()


def _sent(handle: Any, monkeypatch: pytest.MonkeyPatch) -> list[_messages.Message]:
    sent: list[_messages.Message] = []
    queue = handle._impl.api._queue_scene_message

    def record(message: _messages.Message) -> None:
        sent.append(message)
        queue(message)

    monkeypatch.setattr(handle._impl.api, "_queue_scene_message", record)
    return sent


def _received(server: viser.ViserServer, seconds: float = 1.5) -> list[dict[str, Any]]:
    """The messages a viewer that connects now receives within ``seconds``."""
    decompress = zstandard.ZstdDecompressor()
    messages: list[dict[str, Any]] = []
    with connect(f"ws://127.0.0.1:{server.get_port()}",
                 subprotocols=[f"viser-v{viser.__version__}"]) as ws:  # type: ignore[list-item]
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                raw = ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            if not isinstance(raw, bytes):
                continue
            messages += _decode(raw, decompress)
    return messages


def _decode(raw: bytes, decompress: zstandard.ZstdDecompressor) -> list[dict[str, Any]]:
    """viser's wire format: sizes, zstd msgpack, then the arrays, each 8-byte aligned."""
    size, packed = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
    payload = msgspec.msgpack.decode(decompress.decompress(raw[16:16 + packed],
                                                           max_output_size=size))
    arrays, offset = [], 16 + packed
    for length in payload["binaryBufferLengths"]:
        offset += -offset % 8
        arrays.append(raw[offset:offset + length])
        offset += length

    def resolve(value: Any) -> Any:
        if isinstance(value, dict) and "__binary_index" in value:
            return np.frombuffer(arrays[value["__binary_index"]], value["dtype"])
        if isinstance(value, dict):
            return {k: resolve(v) for k, v in value.items()}
        return value

    return [resolve(m) for m in payload["messages"]]


def test_set_props_sends_the_changed_props_in_one_message(
        server: viser.ViserServer, monkeypatch: pytest.MonkeyPatch) -> None:
    node = server.scene.add_line_segments("/rays", np.zeros((1, 2, 3), np.float32),
                                          np.zeros((1, 2, 3), np.uint8), thickness=0.04)
    sent = _sent(node, monkeypatch)
    points = np.arange(7 * 2 * 3, dtype=np.float64).reshape(7, 2, 3)
    colours = np.full((7, 2, 3), 200, np.int64)
    assert set_props(node, points=points, colors=colours)
    assert len(sent) == 1
    update = sent[0]
    assert isinstance(update, _messages.SceneNodeUpdateMessage)
    assert update.name == "/rays" and set(update.updates) == {"points", "colors"}
    # stored as viser stores them: its dtypes, read back through the handle
    assert node.points.dtype == np.float32 and node.colors.dtype == np.uint8
    np.testing.assert_array_equal(node.points, points.astype(np.float32))
    np.testing.assert_array_equal(node.colors, colours)
    # nothing changed: nothing sent; one prop changed: only that one
    assert not set_props(node, points=points, colors=colours)
    assert len(sent) == 1
    points[0, 0, 0] = -1.0
    assert set_props(node, points=points, colors=colours)
    assert set(sent[-1].updates) == {"points"}  # type: ignore[attr-defined]
    assert node.points[0, 0, 0] == -1.0


def test_the_stored_copy_is_not_the_callers_array(server: viser.ViserServer) -> None:
    node = server.scene.add_line_segments("/trail", np.zeros((1, 2, 3), np.float32), (0, 0, 0))
    points = np.ones((3, 2, 3), np.float32)
    set_props(node, points=points)
    points[:] = 5.0
    assert float(node.points.max()) == 1.0
    node.points = np.full((3, 2, 3), 2.0, np.float32)  # viser's setter still works after ours
    assert float(node.points.max()) == 2.0


def test_scalar_props_and_a_removed_node(server: viser.ViserServer,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    mesh = server.scene.add_mesh_simple("/region", np.zeros((3, 3), np.float32),
                                        np.array([[0, 1, 2]], np.uint32), color=(1, 2, 3),
                                        opacity=0.1)
    sent = _sent(mesh, monkeypatch)
    set_props(mesh, color=(235, 120, 0), opacity=0.6)
    assert mesh.color == (235, 120, 0) and mesh.opacity == 0.6
    assert len(sent) == 1 and set(sent[0].updates) == {"color", "opacity"}  # type: ignore[attr-defined]
    with pytest.raises(TypeError, match="not an array"):
        set_props(mesh, opacity=np.ones(2))
    mesh.remove()
    with pytest.raises(RuntimeError, match="removed"):
        set_props(mesh, opacity=0.2)


def test_set_pose(server: viser.ViserServer, monkeypatch: pytest.MonkeyPatch) -> None:
    robot = server.scene.add_frame("/robot", show_axes=False)
    sent = _sent(robot, monkeypatch)
    set_pose(robot, (1.0, 2.0, 0.0), (np.float64(0.5), 0.0, 0.0, 0.5))
    np.testing.assert_array_equal(robot.position, [1.0, 2.0, 0.0])
    np.testing.assert_array_equal(robot.wxyz, [0.5, 0.0, 0.0, 0.5])
    assert [type(m).__name__ for m in sent] == ["SetPositionMessage", "SetOrientationMessage"]
    assert all(type(v) is float for v in sent[1].wxyz)  # type: ignore[attr-defined]
    set_pose(robot, (1.0, 2.0, 0.0), (0.5, 0.0, 0.0, 0.5))
    set_pose(robot, (1.5, 2.0, 0.0), (0.5, 0.0, 0.0, 0.5))
    assert [type(m).__name__ for m in sent[2:]] == ["SetPositionMessage"]


def test_a_viewer_that_connects_later_sees_the_updates(server: viser.ViserServer) -> None:
    node = server.scene.add_line_segments("/rays", np.zeros((1, 2, 3), np.float32),
                                          np.zeros((1, 2, 3), np.uint8))
    robot = server.scene.add_frame("/robot", show_axes=False)
    set_props(node, points=np.full((2, 2, 3), 3.0), colors=np.full((2, 2, 3), 9))
    set_props(node, points=np.full((2, 2, 3), 4.0), colors=np.full((2, 2, 3), 9))
    set_pose(robot, (1.0, 2.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    messages = _received(server)
    updates = [m for m in messages if m["type"] == "SceneNodeUpdateMessage"
               and m["name"] == "/rays"]
    assert updates, "the new viewer got no update of /rays"
    # applied in order, the updates end at the newest points and colours
    state = {k: v for update in updates for k, v in update["updates"].items()}
    assert state["points"].dtype == np.float32 and state["points"].tolist() == [4.0] * 12
    assert state["colors"].dtype == np.uint8 and state["colors"].tolist() == [9] * 12
    positions = [m["position"] for m in messages if m["type"] == "SetPositionMessage"
                 and m["name"] == "/robot"]
    assert positions[-1] == [1.0, 2.0, 0.0]


@pytest.mark.parametrize("first, later", [((0, 0, 0), np.zeros((2, 2, 3), np.uint8)),
                                          (np.zeros((2, 2, 3), np.uint8), (10, 20, 30))])
def test_a_line_node_keeps_the_kind_of_colours_it_was_made_with(
        server: viser.ViserServer, first: Any, later: Any) -> None:
    # viser's client keeps the line shader compiled for the first kind: one colour, then per
    # segment, drew every segment white
    points = np.zeros((2, 2, 3), np.float32)
    node = server.scene.add_line_segments("/lines", points, first)
    with pytest.raises(ValueError, match="/lines: created with"):
        set_props(node, colors=later)
    assert set_props(node, colors=(1, 2, 3) if isinstance(first, tuple) else first + 1)


def test_the_landmark_scans_are_made_with_per_segment_colours(
        server: viser.ViserServer, monkeypatch: pytest.MonkeyPatch) -> None:
    from app.web.scene.overlays import PerceptionView
    from sim.simulator import Observation

    sent: list[_messages.Message] = []
    queue = server.scene._queue_scene_message
    monkeypatch.setattr(server.scene, "_queue_scene_message",
                        lambda message: (sent.append(message), queue(message))[1])
    view = PerceptionView(server.scene)
    obs = Observation(landmarks=np.array([3, -1]), lines_robot=np.zeros((0, 4)),
                      lines_world=np.zeros((0, 4)), ray_ends=np.array([[1.0, 0.0], [0.0, 1.0]]),
                      ray_walls=np.array([5, -1]), ray_dropped=np.array([False, False]))
    view.show((0.0, 0.0, 0.0), obs)
    (made,) = [m for m in sent if isinstance(m, _messages.LineSegmentsMessage)
               and m.name == "/live/perception/rays"]
    assert made.props.colors.ndim == 3
    (update,) = [m for m in sent if isinstance(m, _messages.SceneNodeUpdateMessage)
                 and m.name == "/live/perception/rays"]
    assert update.updates["colors"].shape == (2, 2, 3)
