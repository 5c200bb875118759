"""Compile the compiled kernels before they are first needed, once per machine.

numba compiles a kernel at its first call and keeps it in its cache (``cache=True``, next to
the sources). On a new machine the first call of the live learner's kernels took 19-26 s, and
a training's first 12 s more: a server's first tab showed no scene for that long, and its first
training sat at 0 %, and ``rlpr-lab evaluate`` printed nothing for 25 s. :func:`compile_kernels`
makes those first calls up front and says so when it takes a while: ``rlpr-lab serve`` before
it serves, and ``train``, ``reproduce``, ``demo build`` and ``evaluate`` before their runs,
each for the parts it runs (:data:`Part`). Where the kernels are cached it only loads them,
in 0.6-0.7 s.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Literal

Part = Literal["live", "training", "evaluation"]

NOTICE_AFTER = 3.0
"""Seconds after which the kernels count as not cached (loading them took 0.6-0.7 s here;
compiling them from nothing, 25-35 s: 25 s for the evaluation alone, 34 s for the
training alone, 32-35 s for two parts, the second in a second process)."""


def warm_live() -> None:
    """The kernels of a session stepping live: tabular and GRLPR, both RLPR variants; the
    robot placed by hand with its noise frozen (a lesson's step); a policy file read."""
    from app.web.session.exploring_agent import ExploringAgent
    from app.web.session.live_agent import LiveAgent
    from rlpr.qlambda import LearnConfig
    from sim.config import SimConfig
    from sim.loading import load_world

    world = load_world("office")
    for grlpr in (False, True):
        agent = LiveAgent(world, SimConfig(rho=5.0), LearnConfig(grlpr=grlpr),
                          variant="split" if grlpr else "eq1")
        agent.run(50)
        agent.step()
    explorer = ExploringAgent(world, SimConfig(rho=5.0), LearnConfig())
    explorer.run(1)
    explorer.freeze_noise(True)
    explorer.place((3.0, 5.0, 0.0))
    _read_policy_back(agent.table)


def _read_policy_back(table: Any) -> None:
    """Write ``table`` as a policy file and read it back (rebuilding a table's index)."""
    import tempfile
    from pathlib import Path

    from rlpr.policy import load_policy, policy_bytes

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "policy.npz"
        path.write_bytes(policy_bytes(table, {"world": "office", "variant": "split",
                                              "grlpr": True, "num_actions": 3}))
        load_policy(path)


def warm_training() -> None:
    """The kernels of a training with its test blocks (``rlpr.training.run_training``)."""
    from rlpr.qlambda import LearnConfig
    from rlpr.training import TrainConfig, new_state, run_training
    from sim.loading import load_world

    config = TrainConfig(episodes=2, test_every=1, learn=LearnConfig(grlpr=True))
    run_training(new_state(config, load_world("office")))


def warm_evaluation() -> None:
    """The kernel of greedy evaluation runs (``rlpr.evaluation.evaluate``: ``rlpr-lab
    evaluate``, the reproduction's wander runs, the demo policies' checks)."""
    from rlpr.evaluation import EvalConfig, LoadedPolicy, evaluate
    from rlpr.qtable import new_table
    from sim.config import SimConfig
    from sim.loading import load_world

    sim = SimConfig()
    table = new_table(sim.num_rays + 1, sim.num_actions, 1, rows=16)
    evaluate(LoadedPolicy(table, False, "eq1", "tabular"), load_world("office"), sim,
             EvalConfig(runs=1, steps=5))


def _warm(parts: Sequence[Part]) -> None:
    module = sys.modules[__name__]
    for part in parts:
        getattr(module, f"warm_{part}")()


class Compiling:
    """Kernels being compiled (or loaded) in a thread of this process, and the later parts in
    a second process meanwhile when that is slow (:func:`start_compiling`)."""

    def __init__(self, parts: Sequence[Part], parallel: bool = True) -> None:
        """``parallel``: when slow, the later parts in a second process beside the first
        (False: after it, so the first gets the machine: a server's tabs wait for it)."""
        self._parts = tuple(parts)
        self._done, self._first = threading.Event(), threading.Event()
        self._failed: list[BaseException] = []
        self._helper: Any = None
        self._lock = threading.Lock()
        self._start = time.perf_counter()
        self.seconds: float | None = None
        self._thread = threading.Thread(target=self._run, name="compile-kernels", daemon=True)
        self._thread.start()
        if parallel and len(self._parts) > 1:
            threading.Thread(target=self._second_process, name="compile-helper",
                             daemon=True).start()

    def _second_process(self) -> None:
        """Not cached (the first part is still at it after NOTICE_AFTER): the later parts
        in a second process meanwhile (compiling is single-threaded)."""
        if self._first.wait(NOTICE_AFTER):
            return
        with self._lock:
            if not self._first.is_set():
                self._helper = multiprocessing.get_context("spawn").Process(
                    target=_warm, args=(self._parts[1:],), name="compile-kernels", daemon=True)
                self._helper.start()

    def _run(self) -> None:
        try:
            _warm(self._parts[:1])
            self._mark("ready")
            with self._lock:
                self._first.set()
                helper = self._helper
            if helper is None:
                _warm(self._parts[1:])
            else:
                helper.join()
        except BaseException as error:  # re-raised by wait() in the caller's thread
            self._failed.append(error)
            self._mark("failed")
        finally:
            self._first.set()
            self.seconds = time.perf_counter() - self._start
            self._done.set()

    @staticmethod
    def _mark(state: str) -> None:
        """A tab's kernels are there (or failed): the worker processes wait for this file
        (:func:`wait_until_ready`)."""
        marker = os.environ.get(READY_MARKER)
        if marker:
            with contextlib.suppress(OSError):
                Path(marker).write_text(state)

    def ready_for_tabs(self, timeout: float | None = None) -> bool:
        """The first part (a tab's kernels) is there."""
        return self._first.wait(timeout)

    @property
    def done(self) -> bool:
        return self._done.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        """Wait up to ``timeout`` s; True once done (a failed compile raises its error)."""
        self._done.wait(timeout)
        if self._failed:
            raise self._failed[0]
        return self._done.is_set()


READY_MARKER = "RLPR_LAB_KERNELS_READY_FILE"
"""Environment variable naming the file the serving process writes once its kernels are
compiled: its worker processes (``serve --workers N``), which inherit it, wait for that file
before they set a tab up, instead of all compiling the same kernels at once."""
_current: Compiling | None = None


def start_compiling(parts: Sequence[Part] = ("live", "training")) -> Compiling:
    """Start compiling (or loading) the kernels of ``parts`` in the background, and remember
    it: :func:`wait_until_ready` (a tab's setup) waits for it, ``/api/health`` reports it."""
    global _current
    _current = Compiling(parts, parallel=False)  # a tab's kernels first
    return _current


def compiling() -> bool:
    """Are this process's (or the serving process's) kernels still being compiled?"""
    if _current is not None:
        return not _current.ready_for_tabs(0)
    marker = os.environ.get(READY_MARKER)
    return marker is not None and marker != "" and not Path(marker).exists()


def wait_until_ready(timeout: float = 300.0) -> None:
    """Wait until the kernels :func:`start_compiling` started are there (at most
    ``timeout`` s; a failed compile is logged where it ran, and the caller compiles what
    it needs itself)."""
    if _current is not None:
        _current.ready_for_tabs(timeout)
        return
    deadline = time.monotonic() + timeout
    while compiling() and time.monotonic() < deadline:
        time.sleep(0.2)


def compile_kernels(report: Callable[[str], None],
                    parts: Sequence[Part] = ("live", "training")) -> float:
    """Compile (or load) the kernels of ``parts``; returns the seconds it took. When that
    takes longer than :data:`NOTICE_AFTER`, ``report`` is told what is happening, and the
    later parts are compiled in a second process meanwhile (compiling is single-threaded)."""
    work = Compiling(parts)
    slow = not work.wait(NOTICE_AFTER)
    if slow:
        report("compiling the simulator's and the learner's kernels for this machine; "
               "once, then they are cached (about half a minute) ...")
    work.wait()
    seconds = work.seconds or 0.0
    if slow:
        report(f"kernels compiled in {seconds:.0f} s")
    return seconds


def main(argv: Sequence[str]) -> int:
    """``python -m app.warmup [PART ...]``: compile (or load) the named parts' kernels, all
    three by default, before a test run or a class (the test script runs it beside the lint)."""
    parts = tuple(argv) or ("live", "training", "evaluation")
    unknown = [part for part in parts if part not in ("live", "training", "evaluation")]
    if unknown:
        print(f"app.warmup: unknown part {unknown[0]!r}: expected live, training or evaluation",
              file=sys.stderr)
        return 2
    seconds = compile_kernels(lambda line: print(f"app.warmup: {line}", flush=True),
                              parts)  # type: ignore[arg-type]
    print(f"app.warmup: {', '.join(parts)} ready in {seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
