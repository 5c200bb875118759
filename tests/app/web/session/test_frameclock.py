"""The frame clock: fair turns, one rate for every session, reduced when painting is late
(issue 13). Sessions here are plain threads painting through one clock, so the tests do not
depend on viser or on the machine's speed beyond "painting takes this long"."""

from __future__ import annotations

import itertools
import threading
import time
from collections import Counter
from collections.abc import Callable

from app.web.panel.view import rate_markdown
from app.web.session.frameclock import MIN_RATE, FrameClock
from app.web.session.inbox import Play, SetSpeed
from app.web.session.session import Session
from app.web.session.world_view import load_world_view


def _painters(clock: FrameClock, count: int, paint_seconds: float, seconds: float) -> Counter[int]:
    """``count`` threads that each ask for a frame every ``clock.interval`` (as sessions do)
    and hold the turn ``paint_seconds``; frames painted per thread."""
    painted: Counter[int] = Counter()
    stop = threading.Event()

    def run(k: int) -> None:
        next_frame = time.monotonic()
        while not stop.is_set():
            now = time.monotonic()
            if now < next_frame:
                time.sleep(next_frame - now)
                continue
            began = [now]

            def draw(k: int = k, began: list[float] = began) -> None:
                began[0] = time.monotonic()
                painted[k] += 1
                time.sleep(paint_seconds)

            clock.paint(now, draw)
            next_frame = began[0] + clock.interval

    threads = [threading.Thread(target=run, args=(k,)) for k in range(count)]
    for thread in threads:
        thread.start()
    time.sleep(seconds)
    stop.set()
    for thread in threads:
        thread.join(5)
    return painted


def test_an_overloaded_clock_gives_every_session_the_same_lower_rate() -> None:
    # 12 sessions that would like 30 frames/s, 5 ms of painting each: 1.8 s of painting a
    # second, far more than there is. Everyone must get the same share, and the rate drops.
    clock = FrameClock(30.0)
    painted = _painters(clock, 12, 0.005, 4.0)
    assert len(painted) == 12
    counts = sorted(painted.values())
    assert counts[0] >= 0.8 * counts[-1], counts  # nobody starves
    assert clock.reduced and MIN_RATE <= clock.rate < 20.0
    assert sum(counts) / 4.0 < 12 * 30 * 0.75


def test_a_clock_with_room_keeps_the_full_rate() -> None:
    clock = FrameClock(30.0)
    painted = _painters(clock, 3, 0.0005, 2.0)
    assert not clock.reduced and clock.rate == 30.0
    assert min(painted.values()) >= 0.7 * 30 * 2.0


def _late_frames(clock: FrameClock, seconds: float, draw: Callable[[], None]) -> None:
    """Frames asked for 30 times a second, each 20 ms after it was due (0.6 of the
    interval: late by any measure), painted by ``draw``."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        began = time.monotonic()
        clock.paint(began - 0.02, draw)
        time.sleep(max(0.0, began + 1 / 30 - time.monotonic()))


def test_late_frames_with_room_on_the_core_keep_the_full_rate() -> None:
    # Many sessions whose frames fall due together queue for the turn and are late while the
    # core has room (40 tabs: the rate fell to 1-2 frames/s with the server at 0.7 core).
    clock = FrameClock(30.0)
    _late_frames(clock, 1.5, lambda: None)
    assert not clock.reduced, clock.rate


def test_late_frames_on_a_busy_core_lower_the_rate() -> None:
    def burn() -> None:  # painting that takes the whole frame interval of CPU
        end = time.thread_time() + 1 / 30
        while time.thread_time() < end:
            pass

    clock = FrameClock(30.0)
    _late_frames(clock, 1.5, burn)
    assert clock.reduced


def test_a_fixed_clock_never_changes_its_rate() -> None:
    clock = FrameClock(20.0, adaptive=False)
    _painters(clock, 8, 0.005, 1.5)
    assert clock.rate == 20.0 and not clock.reduced


def test_the_panel_says_when_the_rate_is_reduced() -> None:
    assert rate_markdown(30.0, False) == ""
    note = rate_markdown(11.6, True)
    assert "Reduced frame rate" in note and "**12 frames/s**" in note


def test_steps_wait_for_the_frame_but_keep_the_wall_clock_speed() -> None:
    # At 50 steps/s and 30 frames/s the session wakes once per frame and takes the steps that
    # are due: the step count still follows the clock.
    session = Session("t", load_world_view("office"), publish=lambda _frame: None)
    session.start()
    try:
        session.send(SetSpeed(50.0))
        first = session.send(Play()).result(10)
        time.sleep(3.0)
        state = session.state
        steps = state.total_steps - first.total_steps
        assert 50 * 3.0 * 0.8 <= steps <= 50 * 3.0 * 1.1, steps
        assert 0.6 * 30 * 3.0 <= state.frames - first.frames <= 30 * 3.0 * 1.1
        assert state.frame_rate == 30.0
    finally:
        session.close()


def test_sessions_of_one_clock_share_it() -> None:
    clock = FrameClock(30.0)
    world = load_world_view("office")
    sessions = [Session(f"s{k}", world, publish=lambda _frame: None, clock=clock)
                for k in range(3)]
    for session in sessions:
        session.start()
    try:
        for session in sessions:
            session.send(SetSpeed(None))
            session.send(Play()).result(10)
        time.sleep(1.5)
        assert clock.frames >= 3 * 10
        assert all(session.state.frames > 10 for session in sessions)
    finally:
        for session in sessions:
            session.close()


def _status_times(rate: float, seconds: float) -> list[float]:
    """When a session playing at 50 steps/s under a fixed clock of ``rate`` frames/s set its
    panel's status text (a real SessionView on a viser server)."""
    import contextlib
    import io

    import viser

    from app.web.panel.view import InfoPanel, SessionView
    from sim.config import SimConfig

    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    times: list[float] = []
    world = load_world_view("office")
    view = SessionView(server.scene, server.gui, world, SimConfig(), server.atomic)
    original = InfoPanel._set

    def recording(panel: InfoPanel, key: str, handle: object, content: str) -> None:
        if key == "status":
            times.append(time.monotonic())
        original(panel, key, handle, content)

    session = Session("t", world, publish=view.publish,
                      clock=FrameClock(rate, adaptive=False))
    try:
        InfoPanel._set = recording  # type: ignore[method-assign]
        session.start()
        session.send(SetSpeed(50.0))
        session.send(Play()).result(10)
        time.sleep(0.5)  # after the commanded frames of the start
        start = len(times)
        time.sleep(seconds)
        return times[start:]
    finally:
        InfoPanel._set = original  # type: ignore[method-assign]
        session.close()
        server.stop()


def test_the_panel_text_thins_out_when_the_frame_rate_is_reduced() -> None:
    """At 10 frames/s (a busy server) the text changed every frame, a tenth of each frame's
    server time; now every third frame at most, and at 30 frames/s still 10 times a second."""
    slow = _status_times(10.0, 2.0)
    assert len(slow) >= 2
    assert min(b - a for a, b in itertools.pairwise(slow)) >= 0.28, slow
    fast = _status_times(30.0, 2.0)
    assert min(b - a for a, b in itertools.pairwise(fast)) >= 0.095, fast
    assert len(fast) >= 10  # ~20 in 2 s on an idle machine
