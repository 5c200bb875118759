"""``rlpr-lab record``: a demo recorded into a folder that plays in any browser, no server."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from app.commands.args import add_data_dir_argument, make_out_dir, path_arg
from app.errors import UserError, did_you_mean

DEFAULT_SECONDS = 30.0


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "record", help="record a demo into a folder that plays without a server",
        description="Run a demo (rlpr-lab serve's Demos: the same setup) for S seconds of real "
        "time and write DIR/index.html and DIR/recording.js: a player that shows the robot, "
        "its scans, the detected pieces, the regions lit by psi_r, the bits and the Q values "
        "as recorded, with play, pause, scrub and speed. Host the folder anywhere static (a "
        "course page, python -m http.server) or open index.html directly. The second robot "
        "of a two-robot demo is not recorded. docs/web.md, 'Links and recordings'.")
    from app.web.teaching.demos import DEMOS

    parser.add_argument("--demo", required=True, metavar="NAME",
                        help=f"which demo: {', '.join(d.slug for d in DEMOS)}")
    parser.add_argument("--seconds", type=float, default=DEFAULT_SECONDS, metavar="S",
                        help=f"how long to record, real time (default {DEFAULT_SECONDS:g})")
    parser.add_argument("--fps", type=float, default=None, metavar="F",
                        help="frames kept a second (default 15)")
    parser.add_argument("--out", type=path_arg, required=True, metavar="DIR",
                        help="the folder to write (made if missing)")
    parser.add_argument("--seed", type=int, default=0, help="the session's seed (default 0)")
    add_data_dir_argument(parser)
    parser.set_defaults(run=run_record)


def run_record(args: argparse.Namespace) -> int:
    from app.web.teaching.demos import DEMOS
    from app.web.teaching.recording import DEFAULT_FPS, Recorder, write_recording

    demo = next((d for d in DEMOS if d.slug == args.demo), None)
    if demo is None:
        slugs = [d.slug for d in DEMOS]
        raise UserError(f"--demo: no demo {args.demo!r}{did_you_mean(args.demo, slugs)}; "
                        f"the demos: {', '.join(slugs)}")
    try:
        recorder = Recorder(args.seconds, args.fps or DEFAULT_FPS, title=demo.label,
                            caption=demo.text, armed=False)
    except ValueError as error:
        raise UserError(f"--{error}") from None  # "--seconds: expected ..."
    make_out_dir(args.out, ("index.html", "recording.js"))
    _run_demo(demo, recorder, args.seed, args.data_dir)
    try:
        recording = recorder.recording()
    except ValueError as error:
        raise UserError(str(error)) from None
    written = write_recording(args.out, recording)
    size = sum(path.stat().st_size for path in written)
    print(f"{args.out / 'index.html'}: {len(recording['frames'])} frames, "
          f"{recording['seconds']:.1f} s of {demo.label!r} ({recorder.ended}); "
          f"{size / 1024:.0f} KiB in {len(written)} files")
    return 0


def _run_demo(demo: Any, recorder: Any, seed: int, data_dir: Path | None) -> None:
    """The demo on a session of its own, as a tab runs it, until the recorder is done."""
    from app.commands.args import storage_for
    from app.web.panel.controller import SessionController, TrainingListener
    from app.web.session.job_pool import JobPool
    from app.web.session.session import Session
    from app.web.session.world_view import load_world_view
    from app.web.teaching.stage import Stage

    session = Session("record", load_world_view("office"), seed=seed, publish=recorder.add)
    session.start()
    jobs = JobPool(1)
    try:
        controller = SessionController(session, jobs, storage_for(data_dir),
                                       TrainingListener())
        Stage(controller, _NoPanel(), _NoCompanion()).apply(demo.setup,
                                                            f"demo: {demo.label}")
        recorder.arm()  # from the demo's first frame on, as a tab shows it
        started = time.monotonic()
        while not recorder.wait(0.25):
            elapsed = time.monotonic() - started
            if elapsed > recorder.seconds + 30:  # frames never came
                recorder.finish("no frames came")
            print(f"\rrecording {min(elapsed, recorder.seconds):5.1f} s of "
                  f"{recorder.seconds:g} s, {recorder.frames} frames", end="", file=sys.stderr)
        print(file=sys.stderr)
    finally:
        jobs.close()
        session.close()


class _NoPanel:
    """A session without a panel: nothing to reflect."""

    def reflect_noise(self, sim: object) -> None: ...
    def reflect_speed(self, speed: object) -> None: ...
    def reflect_views(self, views: object) -> None: ...
    def reflect_explore(self, explain_bit: object, freeze: object,
                        hand_learning: object) -> None: ...


class _NoCompanion:
    def set_policy(self, name: str | None) -> None: ...
