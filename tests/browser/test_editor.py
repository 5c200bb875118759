"""The world editor (app/web/editor/mode.py). In a real Chromium: build a small room by clicks on
the scene and drags, watch the problems list empty, save it, find it in storage and
GET /api/worlds, train on it; problems name their cause, a taken landmark id is refused.
The handlers without a browser, on a real viser server: tests/app/web/editor/test_editor.py.

Canvas clicks are aimed from two calibration clicks: the camera looks straight down with +y up,
so ground points map to pixels by one scale and an offset, read off the rays the server got.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from playwright.sync_api import BrowserContext, FrameLocator, Page, expect

from app.web.editor.mode import ClientEditor, EditorRegistry
from app.web.scene.world_scene import ROBOT_COLOUR
from app.web.server.in_thread import LiveApp
from rlpr.training import TrainConfig, new_state, run_training
from sim.validate import reachability
from tests.support.browser import open_viewer, wait_for

CONNECT_TIMEOUT_MS = 60_000
ROOM = [(1.0, 1.0), (7.0, 1.0), (7.0, 5.0), (1.0, 5.0), (1.0, 1.0)]


@pytest.fixture
def editors(live_app: LiveApp) -> Iterator[tuple[EditorRegistry, list[str]]]:
    """The editors the app gives every tab."""
    registry = live_app.context.editors
    assert registry is not None
    yield registry, []
    for editor in registry.all():
        editor.close()


class Canvas:
    """Pixels of the page for ground points, from two calibration clicks."""

    def __init__(self, page: Page, viewer: FrameLocator, editor: ClientEditor) -> None:
        self.page, self.editor = page, editor
        box = viewer.locator("canvas").first.bounding_box()
        assert box is not None
        self.box = box
        pixels = [(box["x"] + box["width"] * fx, box["y"] + box["height"] * fy)
                  for fx, fy in ((0.15, 0.3), (0.5, 0.75))]
        points = [self._clicked_ground(*pixel) for pixel in pixels]
        (u1, v1), (u2, v2) = pixels
        (x1, y1), (x2, y2) = points
        self.scale_x, self.scale_y = (x2 - x1) / (u2 - u1), (y1 - y2) / (v2 - v1)
        assert self.scale_x > 0 and abs(self.scale_x / self.scale_y - 1) < 0.02  # top-down
        self.origin = (u1 - x1 / self.scale_x, v1 + y1 / self.scale_y)

    def _clicked_ground(self, u: float, v: float) -> tuple[float, float]:
        before = self.editor.last_ground_point
        self.page.mouse.click(u, v)
        point: tuple[float, float] = wait_for(
            lambda: self.editor.last_ground_point != before and self.editor.last_ground_point,
            what="the click to reach the editor")
        return point

    def pixel(self, x: float, y: float) -> tuple[float, float]:
        return self.origin[0] + x / self.scale_x, self.origin[1] - y / self.scale_y

    def click(self, x: float, y: float) -> None:
        before = self.editor.last_ground_point
        self.page.mouse.click(*self.pixel(x, y))
        wait_for(lambda: self.editor.last_ground_point != before, what=f"click at ({x}, {y})")
        got = self.editor.last_ground_point
        assert got is not None and np.hypot(got[0] - x, got[1] - y) < 0.08, (x, y, got)

    def drag(self, start: tuple[float, float], end: tuple[float, float], steps: int = 12) -> None:
        (u0, v0), (u1, v1) = self.pixel(*start), self.pixel(*end)
        self.page.wait_for_timeout(500)  # a node made just now must reach the page first
        self.page.mouse.move(u0, v0)
        self.page.mouse.down()
        for k in range(1, steps + 1):
            self.page.mouse.move(u0 + (u1 - u0) * k / steps, v0 + (v1 - v0) * k / steps)
            self.page.wait_for_timeout(60)  # viser sends drag updates at ~20 Hz
        self.page.wait_for_timeout(150)
        self.page.mouse.up()


def open_editor(browser: BrowserContext, live: LiveApp,
                registry: EditorRegistry) -> tuple[Page, FrameLocator, ClientEditor]:
    page = browser.new_page()
    page.goto(live.url)
    viewer = page.frame_locator("#viewer")
    folder = viewer.get_by_text("Editor", exact=True)
    expect(folder).to_be_visible(timeout=CONNECT_TIMEOUT_MS)
    notice = viewer.locator(".mantine-Notification-root", has_text="Software WebGL")
    if notice.count():  # SwiftShader's notice covers the top-left corner of the scene
        notice.locator("button").click()
        expect(notice).to_have_count(0)
    (editor,) = wait_for(registry.all, what="the tab's editor")
    folder.click()
    viewer.get_by_role("checkbox", name="Edit mode").check()
    expect(viewer.get_by_text("World editor", exact=True)).to_be_visible()
    wait_for(lambda: editor.client.scene is not None and editor._scene.root.visible,
             what="edit mode")
    return page, viewer, editor


def tool(viewer: FrameLocator, editor: ClientEditor, name: str) -> None:
    viewer.get_by_role("button", name=name, exact=True).click()
    wait_for(lambda: editor.tool_name == name, what=f"tool {name}")


def field(viewer: FrameLocator, label: str) -> Any:
    """The input of a labelled viser text or number field (see shared/notes/viser-facts.md)."""
    row = viewer.get_by_text(label, exact=True).locator(
        "xpath=ancestor::*[contains(@class, 'Flex-root')][1]")
    return row.locator("input").last


@pytest.mark.slow(seconds=17)
@pytest.mark.browser
def test_build_save_and_train_a_room(
    live_app: LiveApp, editors: tuple[EditorRegistry, list[str]], browser: BrowserContext,
    screenshot: Callable[[Page, str], Path],
) -> None:
    registry, _ = editors
    page, viewer, editor = open_editor(browser, live_app, registry)
    problems = viewer.get_by_text("problems (red in the scene)", exact=False)
    expect(problems).to_be_visible()  # an empty world: no walls, goal, start region

    tool(viewer, editor, "Select")  # ground clicks do nothing with it: calibrate
    canvas = Canvas(page, viewer, editor)
    assert not editor.state.draft.walls

    tool(viewer, editor, "Wall")
    for x, y in ROOM:  # 5 clicks: 4 walls; the last joins the first end, ending the line
        canvas.click(x, y)
    wait_for(lambda: len(editor.state.draft.walls) == 4, what="four walls")
    canvas.click(4.0, 1.0)  # a half wall between start and goal, dragged longer below
    canvas.click(4.0, 2.5)
    viewer.get_by_role("button", name="End line").click()
    walls = [(w.start, w.end) for w in editor.state.draft.walls]
    assert walls == [((1.0, 1.0), (7.0, 1.0)), ((7.0, 1.0), (7.0, 5.0)), ((7.0, 5.0), (1.0, 5.0)),
                     ((1.0, 5.0), (1.0, 1.0)), ((4.0, 1.0), (4.0, 2.5))]
    assert [w.landmark for w in editor.state.draft.walls] == [0, 1, 2, 3, 4]
    canvas.drag((4.0, 2.5), (4.0, 3.5))  # its end sphere
    wait_for(lambda: editor.state.draft.walls[4].end == (4.0, 3.5), what="the end dragged")

    tool(viewer, editor, "Goal")
    canvas.click(2.0, 3.5)
    canvas.click(3.0, 4.5)
    wait_for(lambda: editor.state.draft.goal is not None, what="a goal")
    screenshot(page, "goal-drawn")
    canvas.drag((2.5, 4.0), (5.5, 4.0))  # move it to the other side of the half wall
    goal = ((5.0, 3.5), (6.0, 3.5), (6.0, 4.5), (5.0, 4.5))
    wait_for(lambda: editor.state.draft.goal == goal, what="the goal dragged")

    tool(viewer, editor, "Start")
    canvas.click(1.5, 1.5)
    canvas.click(3.0, 3.0)
    wait_for(lambda: len(editor.state.draft.start_regions) == 1, what="a start region")
    viewer.get_by_role("button", name="Undo").click()
    wait_for(lambda: editor.state.draft.start_regions == (), what="undo")
    viewer.get_by_role("button", name="Redo").click()
    wait_for(lambda: len(editor.state.draft.start_regions) == 1, what="redo")

    expect(viewer.get_by_text("No problems", exact=False)).to_be_visible(timeout=10_000)
    assert editor.wait_validated() == []
    name = field(viewer, "Name")
    name.fill("test-room")
    name.press("Enter")
    wait_for(lambda: editor.state.draft.name == "test-room", what="the name")
    page.wait_for_timeout(500)
    screenshot(page, "built")

    viewer.get_by_role("button", name="Save world").click()
    expect(viewer.get_by_text("Saved 'test-room' (new)", exact=False)).to_be_visible()
    # the saved world is offered at once in the tab's world and transfer-target dropdowns
    wait_for(lambda: "test-room" in live_app.context.hub.world_options(), what="the dropdowns")
    storage = live_app.app.state.api.storage
    world = storage.read_world("test-room")
    listed = httpx.get(f"{live_app.url}api/worlds", timeout=10).json()
    assert {"name": "test-room", "origin": "user", "url": "/api/worlds/test-room"} in listed
    served = httpx.get(f"{live_app.url}api/worlds/test-room", timeout=10).json()
    assert served == world.model_dump(mode="json")
    assert len(world.walls) == 5 and world.walls[4].end == (4.0, 3.5)

    assert reachability(world).reachable
    trained = run_training(new_state(TrainConfig(episodes=300, seed=1), world))
    rows = trained.table.num_rows
    assert trained.episodes_done == 300 and rows > 0
    assert np.isfinite(trained.table.values[:rows]).all()
    assert np.isfinite(trained.table.coarse).all()


@pytest.mark.browser
def test_problems_name_their_cause_and_a_taken_landmark_id_is_refused(
    live_app: LiveApp, editors: tuple[EditorRegistry, list[str]], browser: BrowserContext,
    screenshot: Callable[[Page, str], Path],
) -> None:
    registry, _ = editors
    page, viewer, editor = open_editor(browser, live_app, registry)
    tool(viewer, editor, "Select")
    canvas = Canvas(page, viewer, editor)
    tool(viewer, editor, "Wall")
    for x, y in [(1.0, 1.0), (5.0, 1.0), (5.0, 4.0), (1.0, 4.0), (1.0, 1.0)]:
        canvas.click(x, y)
    tool(viewer, editor, "Goal")
    canvas.click(3.5, 2.5)
    canvas.click(4.5, 3.5)
    tool(viewer, editor, "Start")
    canvas.click(1.5, 1.5)
    canvas.click(2.5, 2.5)
    expect(viewer.get_by_text("No problems", exact=False)).to_be_visible()
    tool(viewer, editor, "Wall")  # the geometry is checked once the world is complete
    canvas.click(3.0, 0.5)  # a wall crossing wall 0
    canvas.click(3.0, 2.0)
    viewer.get_by_role("button", name="End line").click()
    crossing = viewer.get_by_text("it crosses walls[4]", exact=False)
    expect(crossing).to_be_visible()
    crossing.scroll_into_view_if_needed()
    page.wait_for_timeout(500)
    screenshot(page, "crossing")

    tool(viewer, editor, "Select")
    canvas.click(3.0, 3.99)  # on wall 2, away from its ends
    wait_for(lambda: editor.state.selected == 2, what="wall 2 selected")
    expect(viewer.get_by_text("Wall 2", exact=False).first).to_be_visible()
    landmark = field(viewer, "Landmark id")
    landmark.fill("1")
    landmark.press("Enter")
    expect(viewer.get_by_text("taken by wall 1", exact=False)).to_be_visible()
    assert editor.state.draft.walls[2].landmark == 2

    tool(viewer, editor, "Delete")
    canvas.click(3.0, 1.5)  # on the crossing wall
    wait_for(lambda: len(editor.state.draft.walls) == 4, what="the wall deleted")
    expect(viewer.get_by_text("it crosses walls", exact=False)).to_have_count(0)


def _robot_pixels(page: Page, viewer: FrameLocator) -> int:
    """Pixels of the scene in the live robot's colour (its body seen from above)."""
    from PIL import Image

    shot = viewer.locator("canvas").first.screenshot()
    rgb = np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"), dtype=np.int16)
    return int((np.abs(rgb - np.array(ROBOT_COLOUR)).max(axis=2) <= 20).sum())


@pytest.mark.browser
def test_edit_mode_shows_the_draft_alone_and_gives_the_scene_back(
        live_app: LiveApp, editors: tuple[EditorRegistry, list[str]],
        browser: BrowserContext) -> None:
    """The draft used to be drawn over the live world, with the robot driving across it."""
    registry, _ = editors
    page, viewer = open_viewer(browser, live_app)  # its notice dismissed: it covers the scene
    folder = viewer.get_by_text("Editor", exact=True)
    drawn = wait_for(lambda: _robot_pixels(page, viewer) > 50, what="the robot drawn")
    assert drawn
    (editor,) = wait_for(registry.all, what="the tab's editor")
    folder.click()
    viewer.get_by_role("checkbox", name="Edit mode").check()
    wait_for(lambda: _robot_pixels(page, viewer) == 0, what="the live scene hidden")
    viewer.get_by_role("checkbox", name="Edit mode").uncheck()
    wait_for(lambda: _robot_pixels(page, viewer) > 50, what="the live scene back")
    assert not editor._scene.root.visible
    page.close()


# --- the handlers without a browser ----------------------------------------------------------
