"""The trail sends only what changed (issue 13): its old part once per TRAIL_CHUNK steps, the
recent part every frame; together they draw the whole path."""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator

import numpy as np
import pytest
import viser

from app.web.scene.world_scene import TRAIL_CHUNK, TrailView, trail_segments


@pytest.fixture(scope="module")
def scene() -> Iterator[viser.SceneApi]:
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server.scene
    server.stop()


def _drawn(view: TrailView) -> np.ndarray:
    parts = [node.points for node in (view._old, view._recent) if node.visible]
    return np.concatenate(parts) if parts else np.zeros((0, 2, 3), np.float32)


def test_old_and_recent_parts_draw_the_whole_path_and_the_old_one_rarely_changes(
        scene: viser.SceneApi) -> None:
    view = TrailView(scene)
    path = np.cumsum(np.random.default_rng(0).normal(size=(3 * TRAIL_CHUNK + 40, 2)), axis=0)
    sent_old = []
    for k in range(2, len(path) + 1):
        view.show(path[:k], 0, episode=7)
        assert np.array_equal(_drawn(view), trail_segments(path[:k], 0.02))
        sent_old.append(id(view._old.points))
        assert len(view._recent.points) <= TRAIL_CHUNK
    assert len(set(sent_old)) <= len(path) // TRAIL_CHUNK + 1  # once per chunk, not per step


def test_a_cut_trail_and_a_new_episode(scene: viser.SceneApi) -> None:
    view = TrailView(scene)
    path = np.arange(2 * 500, dtype=float).reshape(500, 2)
    view.show(path[100:], 100, episode=1)  # the first 100 points were cut (max_trail)
    assert np.array_equal(_drawn(view), trail_segments(path[100:], 0.02))
    view.show(path[:3], 0, episode=2)
    assert np.array_equal(_drawn(view), trail_segments(path[:3], 0.02))
    view.show(path[:1], 0, episode=3)
    assert not view._old.visible and not view._recent.visible
