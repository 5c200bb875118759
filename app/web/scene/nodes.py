"""Cheaper updates of viser scene nodes for what changes every frame.

viser's property setters are made for convenience: each assignment casts its value through
the type hints (``hint == npt.NDArray[np.float32]`` builds and compares typing aliases),
compares it with the stored one and queues one message per property. A frame of a playing
session assigns a dozen of them, and on this machine each costs 100-200 µs of the painting
thread plus the serialisation of one more message in viser's event loop. :func:`set_props`
sends several properties of one node in one ``SceneNodeUpdateMessage`` (the message carries
a dict of them) and :func:`set_pose` sets position and orientation without the casts.

Both keep the handle's stored state (``handle._impl``) as viser's setters do, so reading a
property back, a client that connects later (the message buffer) and viser's own setters
afterwards all see the same values. They use viser's private ``_impl`` and the scene API's
``_queue_scene_message`` (the path its setters take); the viser version is pinned, and
``tests/app/web/scene/test_nodes.py`` checks the two agree with the setters.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from viser import _messages


def _impl(handle: Any) -> Any:
    impl = handle._impl
    if impl.removed:
        raise RuntimeError(f"Cannot update the removed scene node {impl.name!r}.")
    return impl


def set_props(handle: Any, **values: Any) -> bool:
    """Set the props ``values`` of a scene node, sending those that changed in one message.

    Arrays are converted to the dtype the node stores (``points`` float32, ``colors`` uint8,
    ...); the caller must not change an array after passing it. Returns whether anything was
    sent. (viser's message buffer keeps the newest message per set of props and replays them
    in order to a client that connects later, so it ends at the same state.)
    """
    impl = _impl(handle)
    props = impl.props
    updates: dict[str, Any] = {}
    for name, value in values.items():
        current = getattr(props, name)
        if isinstance(current, np.ndarray):
            array = np.asarray(value, dtype=current.dtype)
            if name == "colors" and isinstance(props, _messages.LineSegmentsProps):
                _check_line_colours(impl.name, current, array)
            if array.shape == current.shape and np.array_equal(array, current):
                continue
            setattr(props, name, array.copy())  # the stored copy; the message sends `array`
            updates[name] = array
        else:
            if isinstance(value, np.ndarray):
                raise TypeError(f"{impl.name}: {name} is not an array property")
            if value == current:
                continue
            setattr(props, name, value)
            updates[name] = value
    if not updates:
        return False
    impl.api._queue_scene_message(_messages.SceneNodeUpdateMessage(impl.name, updates))
    return True


def _check_line_colours(name: str, current: np.ndarray, new: np.ndarray) -> None:
    """A line node keeps the kind of colours it was created with: one colour, shape (3,), or
    one per segment end, (n, 2, 3). viser's client (1.1.1) builds the node's line material with
    three.js's ``vertexColors`` set for the one kind; given the other later, it flips the flag
    on the material it has, and three.js keeps the shader already compiled for it. A node made
    with one colour and then given per-segment ones drew every segment in the material's white
    (the landmark scans came out pale, in some page loads and not others: whether a frame was
    drawn between the two). Raised here, the mistake is found by any test that paints."""
    single = current.shape == (3,)
    if single != (new.shape == (3,)):
        kind, shape = ("one colour", "(3,)") if single else ("per-segment colours", "(n, 2, 3)")
        raise ValueError(
            f"{name}: created with {kind}, so its colours must stay of that kind (shape "
            f"{shape}), got shape {new.shape}: viser's client would keep the line shader "
            "compiled for the first kind")


def set_pose(handle: Any, position: tuple[float, float, float],
             wxyz: tuple[float, float, float, float]) -> None:
    """Move a scene node: position and orientation, each sent only when it changed."""
    impl = _impl(handle)
    queue = impl.api._queue_scene_message
    position = (float(position[0]), float(position[1]), float(position[2]))
    wxyz = (float(wxyz[0]), float(wxyz[1]), float(wxyz[2]), float(wxyz[3]))
    if tuple(impl.position) != position:
        impl.position[:] = position
        queue(_messages.SetPositionMessage(impl.name, position))
    if tuple(impl.wxyz) != wxyz:
        impl.wxyz[:] = wxyz
        queue(_messages.SetOrientationMessage(impl.name, wxyz))


def set_visible_on(scene: Any, name: str, visible: bool) -> None:
    """Show or hide the node ``name`` on ``scene`` (one client's ``client.scene``) only, whoever
    made the node: a tab's editor hides the session's nodes of that tab, including those of a
    shared session that ``server.scene`` broadcasts. (The node's handle, where there is one,
    keeps its own ``visible``: nothing else sets the root's.)"""
    scene._queue_scene_message(_messages.SetSceneNodeVisibilityMessage(name, visible))
