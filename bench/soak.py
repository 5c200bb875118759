"""The soak test (``rlpr-lab bench --only soak``; one minute of it in the test suite).

``rlpr-lab serve --workers 2`` in a subprocess; tabs (websocket viewers, :mod:`bench_clients`)
join and leave for the whole run, each living a few seconds to half a minute, their number
following a wave from 2 up to ``peak`` and back; every session plays at 50 steps/s. Now and
then a saved world and a policy are written and read back through the REST API (what a tab's
panel saves goes through the same :class:`app.storage.Storage`).

The first tenth of the run (one minute of ten) warms the server up; then every tab leaves and
the baseline is taken: the server's memory (RSS, every process), threads and open files. At
the end every tab leaves again and the same are read once the server is quiet (threads and
files back at the baseline, or 30 s). Figures:

* ``soak_errors``: lines of the server's log that report an error (``ERROR``, ``Traceback``,
  ``Exception``);
* ``soak_rss_growth``: RSS at the end over RSS after the warm-up, minus 1 (0.05 = 5 % more);
* ``soak_sessions_left``: sessions the REST API lists after every tab has gone;
* ``soak_threads_delta``, ``soak_fds_delta``: threads and open files at the end less the
  baseline; ``soak_connects`` (and as many disconnects), ``soak_peak_tabs``;
* ``soak_saved_lost``: saved worlds and policies that did not read back as written.
"""

from __future__ import annotations

import asyncio
import json
import math
import random
import time
from dataclasses import dataclass
from typing import Any

import httpx
import numpy as np

from bench.clients import ServedApp, Usage, Viewer, served, usage
from sim.loading import WORLDS_DIR

TAB_SPEED = 50.0
_ERROR_MARKS = ("ERROR", "Traceback", "Exception")


@dataclass
class _Tally:
    connects: int = 0
    disconnects: int = 0
    open_tabs: int = 0
    peak: int = 0
    failures: int = 0  # tabs that could not connect
    saved: int = 0
    lost: int = 0


def _policy_bytes(seed: int) -> bytes:
    from rlpr.policy import policy_bytes
    from rlpr.qtable import table_from_rows
    from rlpr.regions import num_bits

    rng = np.random.default_rng(seed)
    codes = rng.integers(0, 1 << num_bits("eq1"), 4).astype(np.int32)
    keys = np.concatenate([rng.integers(-1, 20, (4, 7)).astype(np.int32), codes[:, None]], axis=1)
    table = table_from_rows(keys, rng.normal(size=(4, 3)), np.zeros((1 << num_bits("eq1"), 3)))
    return policy_bytes(table, {"world": "office", "variant": "eq1", "grlpr": False,
                                "num_actions": 3, "episodes": seed})


async def _tab(url: str, life: float, tally: _Tally) -> None:
    stop = asyncio.Event()
    viewer = Viewer()
    task = asyncio.create_task(viewer.run(url, stop))
    try:
        await asyncio.wait_for(viewer.connected.wait(), 30)
    except TimeoutError:
        tally.failures += 1
        stop.set()
        await asyncio.gather(task, return_exceptions=True)
        return
    tally.connects += 1
    tally.open_tabs += 1
    tally.peak = max(tally.peak, tally.open_tabs)
    await asyncio.sleep(life)
    stop.set()
    await asyncio.gather(task, return_exceptions=True)
    tally.open_tabs -= 1
    tally.disconnects += 1


async def _play_all(http: httpx.AsyncClient, url: str) -> None:
    for state in (await http.get(url + "api/sessions")).json():
        if not state["playing"]:
            for body in ({"command": "speed", "steps_per_second": TAB_SPEED},
                         {"command": "play"}):
                # a tab may have left meanwhile (404, 409): fine
                await http.post(f"{url}api/sessions/{state['id']}/commands", json=body)


async def _save_and_check(http: httpx.AsyncClient, url: str, k: int, tally: _Tally) -> None:
    """Write a world and a policy, read both back."""
    world = json.loads((WORLDS_DIR / "office.json").read_text())
    world["name"] = f"soak-{k % 5}"
    answer = await http.put(f"{url}api/worlds/{world['name']}", json=world)
    policy = _policy_bytes(k)
    stored = await http.put(f"{url}api/policies/soak-{k % 5}", content=policy,
                            headers={"Content-Type": "application/octet-stream"})
    tally.saved += 2
    if answer.status_code not in (200, 201) or stored.status_code not in (200, 201):
        tally.lost += 2
        return
    back = await http.get(f"{url}api/policies/soak-{k % 5}")
    tally.lost += int(back.content != policy)
    got = (await http.get(f"{url}api/worlds/{world['name']}")).json()
    tally.lost += int(got.get("walls") != world["walls"])


def _target(elapsed: float, period: float, peak: int) -> int:
    """A wave from 2 up to ``peak`` and back every ``period`` seconds, staying at the peak
    for a fifth of it (tabs take a while to connect on a busy machine)."""
    phase = (elapsed % period) / period
    return 2 + min(peak - 2, round((peak - 2) * 1.25 * (1 - abs(2 * phase - 1))))


async def _churn(app: ServedApp, seconds: float, peak: int, lives: tuple[float, float],
                 tally: _Tally, seed: int) -> None:
    rng = random.Random(seed)
    tabs: set[asyncio.Task[None]] = set()
    period = min(60.0, seconds / 2)
    start = time.monotonic()
    last_play = last_save = 0.0
    async with httpx.AsyncClient(timeout=30) as http:
        while (now := time.monotonic()) - start < seconds:
            tabs = {t for t in tabs if not t.done()}
            for _ in range(_target(now - start, period, peak) - len(tabs)):
                life = min(rng.uniform(*lives), seconds - (now - start))
                tabs.add(asyncio.create_task(_tab(app.url, max(life, 0.5), tally)))
            if now - last_play > 1.0:
                await _play_all(http, app.url)
                last_play = now
            if now - last_save > 10.0:
                await _save_and_check(http, app.url, tally.saved // 2, tally)
                last_save = now
            await asyncio.sleep(0.2)
    await asyncio.gather(*tabs, return_exceptions=True)


async def _quiet(app: ServedApp, baseline: Usage | None, timeout: float = 30.0) -> Usage:
    """Usage once no session is left and threads and files are back at ``baseline`` (or
    after ``timeout``)."""
    deadline = time.monotonic() + timeout
    async with httpx.AsyncClient(timeout=30) as http:
        while True:
            sessions = (await http.get(app.url + "api/sessions")).json()
            now = usage(app.process.pid)
            back = baseline is None or (now.threads <= baseline.threads
                                        and now.fds <= baseline.fds)
            if (not sessions and back) or time.monotonic() > deadline:
                return now
            await asyncio.sleep(1.0)


def _log_errors(app: ServedApp) -> list[str]:
    """The log's error lines (one per error: a traceback counts once, with its last line,
    the exception, and the line before it, the message that logged it)."""
    lines = app.log.read_text(errors="replace").splitlines()
    errors = []
    for k, line in enumerate(lines):
        if not any(mark in line for mark in _ERROR_MARKS) or line.startswith("  "):
            continue
        if line.startswith("Traceback"):
            end = k + 1
            while end < len(lines) and lines[end].startswith((" ", "\t")):
                end += 1
            before = lines[k - 1] if k else ""
            errors.append(" | ".join(filter(None, (before, *lines[k:end + 1][-3:]))))
        elif not (k + 1 < len(lines) and lines[k + 1].startswith("Traceback")):
            errors.append(line)
    return errors


async def _soak(app: ServedApp, seconds: float, peak: int, seed: int) -> dict[str, float]:
    warm = max(10.0, seconds / 10)
    lives = (3.0, 8.0) if seconds < 180 else (5.0, 30.0)
    tally = _Tally()
    await _churn(app, warm, peak, lives, tally, seed)
    baseline = await _quiet(app, None, timeout=15.0)
    await asyncio.sleep(12.0)  # idle worker threads of the server's pools time out
    baseline = await _quiet(app, None, timeout=15.0)
    await _churn(app, seconds - warm, peak, lives, tally, seed + 1)
    end = await _quiet(app, baseline)
    async with httpx.AsyncClient(timeout=30) as http:
        left = len((await http.get(app.url + "api/sessions")).json())
        await _save_and_check(http, app.url, tally.saved // 2, tally)
    return {
        "soak_errors": float(len(_log_errors(app))),
        "soak_rss_growth": end.rss_bytes / baseline.rss_bytes - 1.0,
        "soak_sessions_left": float(left),
        "soak_threads_delta": float(end.threads - baseline.threads),
        "soak_fds_delta": float(end.fds - baseline.fds),
        "soak_connects": float(tally.connects),
        "soak_disconnects": float(tally.disconnects),
        "soak_connect_failures": float(tally.failures),
        "soak_peak_tabs": float(tally.peak),
        "soak_saved": float(tally.saved),
        "soak_saved_lost": float(tally.lost),
        "soak_baseline_rss_mb": baseline.rss_bytes / 2**20,
        "soak_seconds": seconds,
    }


def measure_soak(seconds: float = 600.0, *, peak: int = 20, workers: int = 2,
                 seed: int = 0) -> dict[str, Any]:
    """Run the soak; the figures of the module docstring, plus ``log_errors`` (the lines)."""
    with served(workers=workers) as app:
        figures: dict[str, Any] = asyncio.run(_soak(app, seconds, peak, seed))
        figures["log_errors"] = _log_errors(app)[:20]
    return figures


def bench(settings: Any) -> dict[str, float]:
    """The ``soak`` entry of ``rlpr-lab bench``: ten minutes (``--quick``: one)."""
    minutes = 1.0 if getattr(settings, "repeats", 3) == 1 else 10.0
    figures = measure_soak(60.0 * minutes)
    for line in figures.pop("log_errors"):
        print(f"rlpr-lab bench: soak: server log: {line}")
    return {k: float(v) for k, v in figures.items() if isinstance(v, int | float)
            and not math.isnan(v)}
