"""app.web.session.cores: a serving process runs on one core, its trainings on all of them."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

_PROBE = r"""
import json, os, sys, threading, time
from app.web.session.cores import tune_interpreter, unpin_this_thread
before = sorted(os.sched_getaffinity(0))
stop = threading.Event()
old = threading.Thread(target=stop.wait); old.start()  # a thread that exists before
tune_interpreter(core_index=int(sys.argv[1]), pin=sys.argv[2] == "pin")
seen = {}
def new_thread():
    seen["new"] = sorted(os.sched_getaffinity(0))
    unpin_this_thread()
    seen["unpinned"] = sorted(os.sched_getaffinity(0))
t = threading.Thread(target=new_thread); t.start(); t.join()
seen["old"] = sorted(os.sched_getaffinity(old.native_id))
seen["main"] = sorted(os.sched_getaffinity(0))
stop.set(); old.join()
print(json.dumps({"before": before, "switch": sys.getswitchinterval(), **seen}))
"""


def _probe(core_index: int, pin: bool) -> dict[str, list[int] | float]:
    out = subprocess.run([sys.executable, "-c", _PROBE, str(core_index),
                          "pin" if pin else "free"], capture_output=True, text=True,
                         check=True, timeout=60).stdout
    result: dict[str, list[int] | float] = json.loads(out)
    return result


@pytest.mark.slow(seconds=7)
def test_a_serving_process_runs_on_one_core_and_its_trainings_on_all() -> None:
    for index in (0, 1, 3):
        seen = _probe(index, pin=True)
        cores = seen["before"]
        assert isinstance(cores, list)
        # with one core there is nothing to choose: the process stays as it was
        one = [cores[index % len(cores)]] if len(cores) > 1 else cores
        # every thread: the main one, one that existed before, one started after
        assert seen["main"] == one and seen["old"] == one and seen["new"] == one
        assert seen["unpinned"] == cores  # a background training's thread
        assert seen["switch"] == pytest.approx(0.001)


def test_the_front_of_workers_stays_on_every_core() -> None:
    seen = _probe(0, pin=False)
    assert seen["main"] == seen["before"] == seen["new"] == seen["unpinned"]
    assert seen["switch"] == pytest.approx(0.001)


def test_serve_tunes_only_a_process_that_serves(monkeypatch: pytest.MonkeyPatch,
                                                tmp_path: object) -> None:
    """`rlpr-lab serve` asks for the tuning (WebSettings.tune_process), done when the app's
    lifespan starts: a test that runs the command with uvicorn's run faked, in its own
    process, keeps its cores and switch interval."""
    import uvicorn

    from app.cli import main

    seen = {}

    def fake_run(self: uvicorn.Server, sockets: object = None) -> None:
        seen["ran"] = True

    monkeypatch.setattr(uvicorn.Server, "run", fake_run)
    affinity = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    switch = sys.getswitchinterval()
    assert main(["serve", "--port", "0", "--no-browser", "--data-dir", str(tmp_path)]) == 0
    assert seen["ran"]
    assert sys.getswitchinterval() == switch
    if affinity is not None:
        assert os.sched_getaffinity(0) == affinity


def test_viser_runs_on_asyncios_own_loop_even_under_uvloops_policy() -> None:
    # viser sets asyncio Events from the painting threads, which only asyncio's loop tolerates
    import asyncio

    import uvloop

    from app.web.server.main import new_viser_server

    before = asyncio.get_event_loop_policy()
    uvloop_policy = uvloop.EventLoopPolicy()
    asyncio.set_event_loop_policy(uvloop_policy)  # what uvicorn before 0.36 did
    try:
        server = new_viser_server()
        try:
            loop = server.get_event_loop()
            assert loop.is_running()
            assert not isinstance(loop, uvloop.Loop)
            assert isinstance(loop, asyncio.SelectorEventLoop)
            assert asyncio.get_event_loop_policy() is uvloop_policy
        finally:
            server.stop()
    finally:
        asyncio.set_event_loop_policy(before)
