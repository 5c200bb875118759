"""``rlpr-lab serve``: the web visualiser on one local port."""

from __future__ import annotations

import argparse
import os
import secrets
import socket
import sys
import threading
import time
import webbrowser
from typing import Any
from urllib.parse import quote

import uvicorn

from app.commands.args import add_reading_argument, folder_arg, reading_arg
from app.errors import UserError


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "serve",
        help="start the web visualiser",
        description="Serve the live visualiser: landing page, viewer, REST API (/api) and "
        "its docs (/docs), all on one port. Needs no internet.",
    )
    add = parser.add_argument
    add("--world", default="office", help="world name or JSON file (default: office)")
    add("--host", default="127.0.0.1", help="interface to listen on (default: 127.0.0.1)")
    add("--port", type=int, default=8000, help="port (default: 8000; 0 = any free port)")
    add("--data-dir", type=folder_arg, default=None,
        help="user worlds, policies and runs (default: the per-user data folder)")
    add("--token", default=None,
        help="token that API writes (POST/PUT/DELETE) need as 'Authorization: Bearer TOKEN', "
        "and the viewer as /?token=TOKEN; generated and printed when --host is not a "
        "loopback address")
    add("--shared", action="store_true", help="one presenter session shown to every tab "
        "(always in one process: --workers does not apply)")
    add("--workers", type=workers_arg, default="auto", metavar="N|auto",
        help="spread the tabs' sessions over N processes behind the one port, each tab on "
        "one process for its lifetime; 1 = everything in one process (default: auto, one "
        f"per core, at most {MAX_AUTO_WORKERS}; 1 on one core and with --shared)")
    add_reading_argument(parser, "the reading new sessions simulate and learn under "
                         "(default: the default reading; the panel's Reading dropdown switches "
                         "a session to another)")
    add("--no-browser", action="store_true", help="do not open a browser")
    parser.set_defaults(run=run)


MAX_AUTO_WORKERS = 8
"""``--workers auto`` uses one process per core up to this many (each is ~200 MB)."""


def workers_arg(text: str) -> int | str:
    """``--workers``: ``auto`` or a whole number (checked against 1..64 in :func:`run`)."""
    if text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number or 'auto', got {text!r}") from None


def auto_workers(shared: bool) -> int:
    """What ``--workers auto`` means here: one per core this process may use (at most
    :data:`MAX_AUTO_WORKERS`), and 1 in shared mode, which always runs in one process."""
    from app.web.session.cores import usable_cores

    return 1 if shared else max(1, min(MAX_AUTO_WORKERS, len(usable_cores())))


def has_display() -> bool:
    """Whether opening a browser makes sense (no console browser on a headless Linux box)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def bind(host: str, port: int) -> socket.socket:
    if not 0 <= port <= 65535:
        raise UserError(f"--port: expected 0..65535, got {port}")
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as error:
        sock.close()
        reason = error.strerror or error
        raise UserError(f"cannot listen on {host}:{port} ({reason}); try another --port") from None
    sock.listen(128)
    sock.set_inheritable(True)
    return sock


def url_for(host: str, port: int) -> str:
    shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
    shown = "[::1]" if host == "::" else (f"[{shown}]" if ":" in shown else shown)
    return f"http://{shown}:{port}/"


def run(args: argparse.Namespace) -> int:
    from app.api import is_loopback
    from app.web import WebSettings, create_app
    from app.web.server.main import server_config

    if args.data_dir is not None:
        args.data_dir.mkdir(parents=True, exist_ok=True)
    token = args.token
    if token is not None and (not token.strip() or not token.isascii() or len(token) > 256):
        raise UserError("--token: expected 1 to 256 ASCII characters")
    if token is None and not is_loopback(args.host):
        token = secrets.token_urlsafe(16)
    automatic = args.workers == "auto"
    if automatic:
        args.workers = auto_workers(args.shared)
    if not 1 <= args.workers <= 64:
        raise UserError(f"--workers: expected 1..64, got {args.workers}")
    if not 0 <= args.port <= 65535:
        raise UserError(f"--port: expected 0 to 65535 (0 = any free port), got {args.port}")
    from rlpr.readings import DEFAULT_READING

    reading_arg(args.reading)  # an unknown name is a one-line error
    work = _start_compiling()
    settings = WebSettings(
        world=args.world, host=args.host, port=args.port, data_dir=args.data_dir,
        shared=args.shared, api_token=token, workers=args.workers,
        reading=args.reading or DEFAULT_READING, tune_process=True,
    )
    try:
        app = create_app(settings)
    except ValueError as error:  # sim.loading.WorldError is one
        raise UserError(f"--world {args.world}: {error}") from None
    sock = bind(args.host, args.port)
    url = url_for(args.host, sock.getsockname()[1])
    _compile_in_background(work)
    server = uvicorn.Server(server_config(app))
    print(f"RLPR Lab is serving at {url}  (API docs: {url}docs; Ctrl+C stops)", flush=True)
    print(f"new sessions start under reading {settings.reading}", flush=True)
    if token is not None:
        print(f"API writes need the header 'Authorization: Bearer {token}'", flush=True)
        print(f"the viewer needs the token too: open {url}?token={quote(token, safe='')}",
              flush=True)
    if settings.workers > 1:
        print("--workers does not apply: shared mode runs in one process" if settings.shared
              else f"{settings.workers} worker processes serve the tabs"
              + (" (--workers auto: one per core)" if automatic else ""), flush=True)
    if settings.shared:
        print(f"shared mode: the first tab presents; presenter token: {settings.presenter_token}",
              flush=True)
    if not args.no_browser and has_display():
        opened = url if token is None else f"{url}?token={quote(token, safe='')}"
        threading.Thread(target=_open_when_started, args=(server, opened), daemon=True).start()
    server.run(sockets=[sock])
    return 0


def _open_when_started(server: uvicorn.Server, url: str) -> None:
    for _ in range(300):
        if server.started:
            webbrowser.open(url)
            return
        time.sleep(0.05)


def _start_compiling() -> Any:
    """Compile (or load) the kernels from the start, in the background: the page answers
    meanwhile and a tab is set up once they are there (app.warmup.wait_until_ready; the
    worker processes wait for the file the environment names)."""
    import atexit
    import shutil
    import tempfile

    from app import warmup

    folder = tempfile.mkdtemp(prefix="rlpr-lab-kernels-")
    # as long as the server: every serve had left one behind in the temporary folder
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    os.environ[warmup.READY_MARKER] = os.path.join(folder, "ready")
    return warmup.start_compiling()


def _compile_in_background(work: Any) -> None:
    """Cached kernels load in about a second; on a new machine they take about half a
    minute, once: serve meanwhile, and say so, and say when they are there."""
    from app.warmup import NOTICE_AFTER

    def tell() -> None:
        try:
            if work.wait(NOTICE_AFTER):
                return
            print("compiling the simulator's and the learner's kernels for this machine, once "
                  "(about half a minute): the page answers meanwhile and shows the scene when "
                  "they are ready", flush=True)
            work.wait()
            print(f"kernels compiled in {work.seconds:.0f} s", flush=True)
        except Exception as error:  # each tab compiles what it needs itself then
            print(f"compiling the kernels failed ({error}); tabs compile what they need",
                  flush=True)

    threading.Thread(target=tell, name="kernels-notice", daemon=True).start()
