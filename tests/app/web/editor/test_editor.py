"""The world editor (app/web/editor/mode.py) without a browser: the click, drag and save
handlers on a real viser server. In a real Chromium: tests/browser/test_editor.py.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any, cast

import pytest
import viser

from app.storage import Storage
from app.web.editor.mode import ClientEditor, EditorRegistry
from app.web.editor.pointer import ground_point

ROOM = [(1.0, 1.0), (7.0, 1.0), (7.0, 5.0), (1.0, 5.0), (1.0, 1.0)]


@pytest.fixture
def viser_server() -> Iterator[viser.ViserServer]:
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server
    server.stop()


def make_editor(server: viser.ViserServer, storage: Storage, **options: Any) -> ClientEditor:
    """An editor drawing on the server's shared scene and panel, as a tab's would."""
    camera = SimpleNamespace(position=None, look_at=None, up_direction=None)
    client = SimpleNamespace(scene=server.scene, gui=server.gui, camera=camera, client_id=7)
    return ClientEditor(cast(Any, client), storage, **options)


def build_room(editor: ClientEditor) -> None:
    for x, y in ROOM:
        editor.ground_click((x + 0.04, y - 0.03))  # snapped to the 0.25 m grid
    editor.set_tool("Goal")
    editor.ground_click((5.0, 3.5))
    editor.ground_click((6.0, 4.5))
    editor.set_tool("Start")
    editor.ground_click((1.5, 1.5))
    editor.ground_click((3.0, 3.0))


def test_ground_point_meets_the_ray_with_z_0() -> None:
    assert ground_point((1.0, 2.0, 10.0), (0.1, -0.2, -1.0)) == pytest.approx((2.0, 0.0))
    assert ground_point((1.0, 2.0, 10.0), (0.0, 0.0, 1.0)) is None  # away from the ground
    assert ground_point((1.0, 2.0, -1.0), (0.0, 0.0, -1.0)) is None  # below it already


def test_clicks_and_drags_edit_the_world(viser_server: viser.ViserServer, tmp_path: Path) -> None:
    editor = make_editor(viser_server, Storage(tmp_path))
    try:
        editor.ground_click((1.0, 1.0))
        assert not editor.state.draft.walls  # the first point of a line is pending
        build_room(editor)
        assert [w.start for w in editor.state.draft.walls] == ROOM[:4]
        assert editor.wait_validated() == []
        assert "No problems" in editor.problems.content
        before = editor.state.draft
        goal = ("goal", 0, None)
        editor.dragged(goal, "start", (5.5, 4.0, 0.07), (5.5, 4.0, 0.07))
        for k in range(1, 5):  # updates report the pointer; moves count from the start
            editor.dragged(goal, "update", (5.5 - k, 4.0, 0.07), (5.5 - k * 0.26, 4.0, 0.07))
        editor.dragged(goal, "end", (4.5, 4.0, 0.07), (4.46, 4.0, 0.07))
        assert editor.state.draft.goal == ((4.0, 3.5), (5.0, 3.5), (5.0, 4.5), (4.0, 4.5))
        wall = ("wall", 2, None)  # the top wall, pulled down onto y = 3 between start and goal
        editor.dragged(wall, "start", (4.0, 5.0, 0.09), (4.0, 5.0, 0.09))
        editor.dragged(wall, "end", (4.0, 5.0, 0.09), (4.1, 3.02, 0.09))
        assert [w.start for w in editor.state.draft.walls[2:]] == [(7.0, 3.0), (1.0, 5.0)]
        problems = editor.wait_validated()
        assert [(p.cause.label, p.problem.found) for p in problems] == [
            ("start region 0", "the goal unreachable from it")]
        assert editor.state.undo() and editor.state.undo() and editor.state.draft == before
        editor.set_tool("Delete")
        editor.goal_clicked()
        assert editor.state.draft.goal is None
        editor.set_tool("Select")
        editor.wall_clicked(2)
        assert editor.state.selected == 2 and "Wall 2" in editor.selection.content
    finally:
        editor.close()


def test_save_refuses_problems_and_built_in_names_and_confirms_replacing(
    viser_server: viser.ViserServer, tmp_path: Path,
) -> None:
    saved: list[str] = []
    storage = Storage(tmp_path)
    editor = make_editor(viser_server, storage, on_saved=saved.append)
    try:
        editor._apply(editor.save_world)
        assert editor.message == "Refused: fix the 3 problems first" and saved == []
        build_room(editor)
        editor.state.set_name("office")
        editor._apply(editor.save_world)
        assert "built-in world and read-only" in editor.message
        editor.state.set_name("my-room")
        editor._apply(editor.save_world)
        assert saved == ["my-room"] and "(new)" in editor.message
        assert storage.read_world("my-room") == editor.state.to_world()
        assert "my-room" in editor.begin_with.options
        editor.state.add_wall((4, 1), (4, 3))
        editor._apply(editor.save_world)
        assert "click Save world again" in editor.message and saved == ["my-room"]
        editor._apply(editor.save_world)
        assert saved == ["my-room", "my-room"] and "(replaced)" in editor.message
        assert len(storage.read_world("my-room").walls) == 5
    finally:
        editor.close()


def test_save_needs_the_write_token_when_there_is_one(
    viser_server: viser.ViserServer, tmp_path: Path,
) -> None:
    storage = Storage(tmp_path)
    closed = make_editor(viser_server, storage, read_only=True)
    build_room(closed)
    closed._apply(closed.save_world)
    closed.close()
    assert "saving is off" in closed.message
    guarded = make_editor(viser_server, storage, write_token="s3cret")  # the next tab
    try:
        build_room(guarded)
        guarded._apply(guarded.save_world)
        assert "write token" in guarded.message
        assert [e.origin for e in storage.list_worlds()] == ["built-in"] * len(
            storage.builtin_names())
        setattr(guarded.token, "value", "s3cret")  # noqa: B010  (typed read-only)
        guarded._apply(guarded.save_world)
        assert storage.find_world("my-world").origin == "user"
    finally:
        guarded.close()


def test_copy_of_a_stored_world_and_new_world(viser_server: viser.ViserServer,
                                              tmp_path: Path) -> None:
    editor = make_editor(viser_server, Storage(tmp_path))
    try:
        setattr(editor.begin_with, "value", "office")  # noqa: B010  (typed read-only)
        editor._apply(editor._new_world)
        assert editor.state.draft.name == "office-copy" and editor.name.value == "office-copy"
        assert editor.client.camera.position is not None  # fitted to the copy
        assert editor.state.to_world().walls == Storage(tmp_path).read_world("office").walls
        assert editor.fit_bounds.value is False  # a copy keeps its bounds
        setattr(editor.fit_bounds, "value", True)  # noqa: B010  (typed read-only)
        editor._on_fit_bounds()
        assert editor.state.draft.fixed_bounds is None
        editor.state.undo()
        setattr(editor.begin_with, "value", "empty world")  # noqa: B010  (typed read-only)
        editor._apply(editor._new_world)
        assert not editor.state.draft.walls
        assert editor.state.undo() and editor.state.draft.name == "office-copy"
    finally:
        editor.close()


def test_closing_stops_the_validator(viser_server: viser.ViserServer, tmp_path: Path) -> None:
    registry = EditorRegistry()
    editor = make_editor(viser_server, Storage(tmp_path))
    registry.add(editor)
    assert registry.get(7) is editor
    registry.remove(7)
    assert registry.get(7) is None
    editor._validator.join(5)
    assert not editor._validator.is_alive()
