"""``rlpr-lab serve --workers N`` (issue 13): tabs spread over worker processes behind the one
port, REST across them, one data folder locked across processes."""

from __future__ import annotations

import asyncio
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from app.cli import main
from app.storage import Storage
from app.storage_rules import AlreadyExists
from app.web import WebSettings
from app.web.server.hub import SessionHub
from app.web.server.in_thread import LiveApp, serve_in_thread
from app.web.session.job_pool import JobPool
from bench.clients import Viewer
from rlpr.readings import get_reading, reading_names
from sim.atomic import atomic_write_bytes
from sim.loading import load_world


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveApp]:
    data = tmp_path_factory.mktemp("cluster-data")
    with serve_in_thread(WebSettings(port=0, workers=2, data_dir=data, max_jobs=2)) as live:
        yield live


def _sessions(live: LiveApp) -> list[dict[str, Any]]:
    listed: list[dict[str, Any]] = httpx.get(live.url + "api/sessions", timeout=20).json()
    return listed


async def _with_tabs(live: LiveApp, count: int, then: Any) -> Any:
    stop = asyncio.Event()
    viewers = [Viewer() for _ in range(count)]
    tasks = [asyncio.create_task(v.run(live.url, stop)) for v in viewers]
    try:
        for viewer in viewers:
            await asyncio.wait_for(viewer.connected.wait(), 30)
        deadline = time.monotonic() + 30
        while len(await asyncio.to_thread(_sessions, live)) < count:
            assert time.monotonic() < deadline, "the tabs' sessions did not start"
            await asyncio.sleep(0.2)
        return await asyncio.to_thread(then)
    finally:
        stop.set()
        await asyncio.gather(*tasks, return_exceptions=True)


@pytest.mark.slow(seconds=8)
def test_tabs_are_spread_over_the_workers_and_rest_reaches_each(cluster: LiveApp) -> None:
    def check() -> list[str]:
        ids = sorted(s["id"] for s in _sessions(cluster))
        for session_id in ids:
            answer = httpx.post(f"{cluster.url}api/sessions/{session_id}/commands",
                                json={"command": "step", "count": 3}, timeout=20)
            assert answer.status_code == 200, answer.text
            assert answer.json()["id"] == session_id
            assert answer.json()["total_steps"] == 3
            state = httpx.get(f"{cluster.url}api/sessions/{session_id}", timeout=20).json()
            assert state["total_steps"] == 3
        health = httpx.get(cluster.url + "api/health", timeout=20).json()
        assert health["sessions"] == 4
        return ids

    ids = asyncio.run(_with_tabs(cluster, 4, check))
    workers = {session_id.split("-")[1] for session_id in ids}
    assert workers == {"0", "1"}, ids  # two tabs on each worker
    assert all(s.startswith("tab-") for s in ids)
    deadline = time.monotonic() + 30
    while _sessions(cluster):  # closing the tabs frees their sessions in the workers
        assert time.monotonic() < deadline, _sessions(cluster)
        time.sleep(0.2)


def test_unknown_sessions_are_404_on_every_route(cluster: LiveApp) -> None:
    for session_id in ("tab-1-99", "tab-7-0", "tab-0", "shared"):
        answer = httpx.post(f"{cluster.url}api/sessions/{session_id}/commands",
                            json={"command": "play"}, timeout=20)
        assert answer.status_code == 404, (session_id, answer.text)
        assert httpx.get(f"{cluster.url}api/sessions/{session_id}").status_code == 404


@pytest.mark.slow(seconds=5)
def test_worlds_and_policies_are_one_data_folder(cluster: LiveApp) -> None:
    world = httpx.get(cluster.url + "api/worlds/office").json()
    world["name"] = "cluster-world"
    assert httpx.put(cluster.url + "api/worlds/cluster-world", json=world).status_code in (200, 201)
    names = [w["name"] for w in httpx.get(cluster.url + "api/worlds").json()]
    assert "cluster-world" in names
    assert httpx.get(cluster.url + "api/jobs").json() == []


def test_job_ids_of_several_pools_never_meet() -> None:
    pools = [JobPool(1, first_id=k + 1, id_step=3) for k in range(3)]
    try:
        ids = [pool.submit("x", lambda _ctx: None).id for pool in pools for _ in range(4)]
    finally:
        for pool in pools:
            pool.close()
    assert len(set(ids)) == 12 and min(ids) == 1


_SAVER = """
import sys
from pathlib import Path
from app.storage import Storage
from sim.loading import load_world
world = load_world("office").model_copy(update={"name": "raced"})
try:
    Storage(Path(sys.argv[1])).save_world(world, create=True)
    print("saved")
except Exception as error:
    print(type(error).__name__)
"""


def test_a_save_in_another_process_waits_for_the_folder_lock(tmp_path: Path) -> None:
    storage = Storage(tmp_path)
    with storage._writing():  # what a worker's check-then-write holds
        saver = subprocess.Popen([sys.executable, "-c", _SAVER, str(tmp_path)],
                                 stdout=subprocess.PIPE, text=True)
        time.sleep(3.0)
        assert saver.poll() is None, "the other process did not wait for the lock"
        # our own check-then-write, done while the other process waits
        assert not (storage.worlds_dir / "raced.json").exists()
        world = load_world("office").model_copy(update={"name": "raced"})
        atomic_write_bytes(storage.worlds_dir / "raced.json", world.model_dump_json().encode())
    out, _ = saver.communicate(timeout=60)
    assert out.strip() == AlreadyExists.__name__  # it checked after our write, not before


def test_bad_worker_counts_are_user_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["serve", "--workers", "0", "--no-browser"]) == 2
    assert "--workers: expected 1..64, got 0" in capsys.readouterr().err
    with pytest.raises(SystemExit) as usage:  # argparse: usage and exit code 2
        main(["serve", "--workers", "many", "--no-browser"])
    assert usage.value.code == 2
    assert "expected a number or 'auto', got 'many'" in capsys.readouterr().err


def test_workers_default_to_one_per_core(monkeypatch: pytest.MonkeyPatch,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    """``rlpr-lab serve`` uses every core for a class by default (``--workers auto``), at
    most MAX_AUTO_WORKERS; one core, or shared mode, is one process."""
    from app.cli import build_parser
    from app.commands.serve import MAX_AUTO_WORKERS, auto_workers

    assert build_parser().parse_args(["serve"]).workers == "auto"
    with pytest.raises(SystemExit):
        main(["serve", "--help"])
    assert "(default: auto, one per core" in " ".join(capsys.readouterr().out.split())
    for cores, expected in ((1, 1), (2, 2), (64, MAX_AUTO_WORKERS)):
        monkeypatch.setattr(os, "sched_getaffinity", lambda _pid, n=cores: set(range(n)))
        assert auto_workers(shared=False) == expected
        assert auto_workers(shared=True) == 1


@pytest.mark.slow(seconds=7)
@pytest.mark.parametrize("reading", reading_names())
def test_the_workers_sessions_follow_serve_reading_and_switch_over_rest(
        reading: str, tmp_path: Path) -> None:
    """``serve --workers 2 --reading NAME``: the setting reaches the worker processes, whose
    sessions start under it; a REST 'reading' command switches a worker's session; a bad name
    is a 422 from the front."""
    settings = WebSettings(port=0, workers=2, data_dir=tmp_path / "data", max_jobs=2,
                           reading=reading)
    with serve_in_thread(settings) as live:
        def check() -> None:
            states = _sessions(live)
            assert {s["reading"] for s in states} == {reading}, states
            assert httpx.get(live.url + "api/health", timeout=20).json()["reading"] == reading
            for state in states:
                url = f"{live.url}api/sessions/{state['id']}/commands"
                for name in (*reading_names(), reading):
                    answer = httpx.post(url, json={"command": "reading", "reading": name},
                                        timeout=20)
                    assert answer.status_code == 200, answer.text
                    assert answer.json()["reading"] == name
                    assert answer.json()["sim"] == get_reading(name).sim().model_dump(
                        mode="json")
                bad = httpx.post(url, json={"command": "reading", "reading": "nope"},
                                 timeout=20)
                assert bad.status_code == 422 and "unknown reading 'nope'" in bad.text

        asyncio.run(_with_tabs(live, 2, check))


def test_worlds_saved_or_deleted_through_rest_reach_the_open_panels(tmp_path: Path) -> None:
    """Only the editor's saves updated the world dropdowns of open tabs: a world deleted
    through REST stayed listed ("World not loaded" when picked), a new one did not show."""
    settings = WebSettings(port=0, workers=1, data_dir=tmp_path / "data", max_jobs=1)
    with serve_in_thread(settings) as live:
        hub = live.context.hub
        assert isinstance(hub, SessionHub)
        world = httpx.get(live.url + "api/worlds/office").json()
        world["name"] = "rest-world"

        def check() -> None:
            assert "rest-world" not in hub.world_options()
            put = httpx.put(live.url + "api/worlds/rest-world", json=world, timeout=20)
            assert put.status_code == 201, put.text
            _wait(lambda: "rest-world" in hub.world_options(), "the saved world offered")
            assert httpx.delete(live.url + "api/worlds/rest-world", timeout=20).status_code == 204
            _wait(lambda: "rest-world" not in hub.world_options(), "the deleted world gone")

        asyncio.run(_with_tabs(live, 1, check))


def _wait(condition: Any, what: str, seconds: float = 20.0) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, what
        time.sleep(0.1)


def _health(live: LiveApp) -> dict[str, Any]:
    answer: dict[str, Any] = httpx.get(live.url + "api/health", timeout=20).json()
    return answer


def _kill_worker(live: LiveApp, index: int) -> None:
    pool = live.context.hub._pool  # type: ignore[attr-defined]
    process = pool.workers[index].process
    process.kill()
    process.wait(10)


@pytest.mark.slow(seconds=11)
def test_a_worker_that_dies_is_started_again_with_ids_of_its_own(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    """A worker killed (a crash, the OOM killer) took half the class's capacity for the rest of
    the lecture, and /api/health still said two workers. Now it is started again: health says
    how many serve, its tabs reconnect, and its new sessions' ids are not the dead one's."""
    settings = WebSettings(port=0, workers=2, data_dir=tmp_path / "data", max_jobs=2)
    with serve_in_thread(settings) as live:
        health = _health(live)
        assert (health["workers"], health["workers_running"]) == (2, 2)
        pool = live.context.hub._pool  # type: ignore[attr-defined]
        first = pool.workers[1].process.pid
        _kill_worker(live, 1)
        _wait(lambda: pool.workers[1].process.pid != first and pool.workers[1].alive,
              "worker 1 started again", 60)
        assert _health(live)["workers_running"] == 2
        assert pool.restarts == 1

        def check() -> None:
            ids = sorted(s["id"] for s in _sessions(live))
            assert len(ids) == 2, ids
            assert ids[0].startswith("tab-0-") and ids[1].startswith("tab-1-r1-"), ids
            answer = httpx.post(f"{live.url}api/sessions/{ids[1]}/commands",
                                json={"command": "step", "count": 2}, timeout=20)
            assert answer.status_code == 200, answer.text
            assert answer.json()["total_steps"] == 2
            stale = ids[1].replace("-r1-", "-")  # the ended process's id for that client
            assert httpx.get(f"{live.url}api/sessions/{stale}").status_code == 404

        asyncio.run(_with_tabs(live, 2, check))
    assert "worker 1 ended" in caplog.text and "worker 1 started again" in caplog.text


@pytest.mark.slow(seconds=7)
def test_a_worker_that_keeps_dying_is_left_stopped_and_the_other_serves(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        caplog: pytest.LogCaptureFixture) -> None:
    monkeypatch.setattr("app.web.server.workers.MAX_RESTARTS", 0)
    settings = WebSettings(port=0, workers=2, data_dir=tmp_path / "data", max_jobs=2)
    with serve_in_thread(settings) as live:
        _kill_worker(live, 0)
        _wait(lambda: _health(live)["workers_running"] == 1, "health: one worker serving")
        ids = asyncio.run(_with_tabs(live, 2, lambda: sorted(s["id"] for s in _sessions(live))))
        assert all(i.startswith("tab-1-") for i in ids), ids  # both tabs on the living worker
    assert "left stopped" in caplog.text


def test_a_restarted_workers_ids_never_meet_the_ended_ones() -> None:
    from app.web.server.workers import _WORKER_OF, first_job_id, tab_prefix

    assert tab_prefix(1, 0) == "tab-1-" and tab_prefix(1, 2) == "tab-1-r2-"
    for generation in range(3):
        match = _WORKER_OF.fullmatch(tab_prefix(1, generation) + "17")
        assert match is not None and match.group(1) == "1"
    ids = [{first_job_id(index, 2, generation) + 2 * k for k in range(1000)}
           for index in range(2) for generation in range(3)]
    assert sum(map(len, ids)) == len(set().union(*ids))
