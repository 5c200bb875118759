"""The REST API under ``/api``: health, sessions and their commands, jobs (worlds, policies and
runs are in :mod:`app.api`)."""

from __future__ import annotations

from concurrent.futures import CancelledError
from typing import Annotated, Any, Literal

import viser
from fastapi import APIRouter, Header, HTTPException
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from app.api.deps import WriteAccess, same_token
from app.api.errors import ErrorBody
from app.api.guard import media_type
from app.warmup import compiling
from app.web.server.context import Context, SessionLike
from app.web.session.inbox import Command, Pause, Play, Reset, SetReading, SetSpeed, Step
from app.web.session.job_pool import JobInfo
from app.web.session.session_reading import check_reading
from app.web.session.session_state import SessionState
from app.web.session.world_view import all_world_names
from app.web.teaching.demos import DEMOS
from app.web.teaching.folders import lesson_label
from app.web.teaching.lessons import LESSONS_DIR, load_lessons
from app.web.teaching.stage import demo_policy_names
from rlpr.readings import reading_names

router = APIRouter(prefix="/api")
COMMAND_TIMEOUT = 10.0


class Health(BaseModel):
    status: Literal["ok"]
    viser_version: str
    world: str
    world_source: str = Field(description="The world file's name (not its folder), or "
                              "'placeholder'.")
    shared: bool
    sessions: int
    workers: int = Field(description="Processes the tabs' sessions run in (serve --workers).")
    workers_running: int = Field(description="How many of them serve now: fewer while one that "
                                 "ended is being started again, or after one ended for good.")
    reading: str = Field(description="The reading new sessions start under (serve --reading).")
    readings: list[str] = Field(description="The named readings a session can switch to.")
    kernels: Literal["ready", "compiling"] = Field(
        "ready", description="'compiling': on a new machine the simulator's kernels are "
        "still being compiled (once, about half a minute); tabs are set up once they are "
        "there.")


class CommandRequest(BaseModel):
    """One command for a session, taking effect before its next step."""

    # a misspelt field is an error, not a default; "3" or true for a count is an error, not 3
    # or 1 (the worlds' and policies' routes take no such casts either)
    model_config = ConfigDict(extra="forbid", strict=True)

    command: Literal["play", "pause", "step", "reset", "speed", "reading"]
    count: int = Field(1, ge=1, le=10_000, description="Steps to take (command 'step').")
    steps_per_second: float | None = Field(
        10.0, ge=0.1, le=1e6, allow_inf_nan=False,
        description="Speed (command 'speed'), 0.1 to 1,000,000 steps a second; null = as fast "
        "as possible.")
    reading: str | None = Field(
        None, max_length=100, description="Command 'reading': simulate and learn under this "
        "named reading (GET /api/health lists them); a new, empty learner, world and noise "
        "kept.")

    @field_validator("reading")
    @classmethod
    def _known(cls, name: str | None) -> str | None:
        return None if name is None else check_reading(name)

    @model_validator(mode="after")
    def _reading_given(self) -> CommandRequest:
        if self.command == "reading" and self.reading is None:
            raise ValueError("command 'reading' needs 'reading': the name of a reading")
        return self

    def to_command(self) -> Command:
        match self.command:
            case "play":
                return Play()
            case "pause":
                return Pause()
            case "step":
                return Step(self.count)
            case "reset":
                return Reset()
            case "speed":
                return SetSpeed(self.steps_per_second)
            case "reading":
                assert self.reading is not None  # checked by _reading_given
                return SetReading(self.reading)


@router.head("/health", include_in_schema=False)  # uptime probes ask with HEAD
@router.get("/health")
def health(context: Context) -> Health:
    return Health(
        status="ok",
        viser_version=viser.__version__,
        world=context.world.name,
        world_source=context.world.source_name,
        shared=context.settings.shared,
        sessions=len(context.hub.sessions()),
        workers=1 if context.settings.shared else context.settings.workers,
        workers_running=1 if context.running is None else context.running(),
        reading=context.settings.reading,
        readings=reading_names(),
        kernels="compiling" if compiling() else "ready",
    )


@router.get("/sessions")
def sessions(context: Context) -> list[SessionState]:
    return [session.state for session in context.hub.sessions()]


def _session(context: Context, session_id: str) -> SessionLike:
    session = context.hub.get(session_id)
    if session is None:
        shown = repr(session_id[:60]) + ("..." if len(session_id) > 60 else "")
        raise HTTPException(404, f"no session {shown} (GET /api/sessions lists them)")
    return session


_INVALID: dict[int | str, dict[str, Any]] = {422: {
    "model": ErrorBody,
    "description": "a request that does not fit the schema: 'detail' names the field and what "
                   "it expected"}}


@router.get("/sessions/{session_id}", responses=_INVALID)
def session_state(context: Context, session_id: str) -> SessionState:
    return _session(context, session_id).state


@router.post("/sessions/{session_id}/commands", responses=_INVALID,
             dependencies=[WriteAccess, media_type("application/json", "a command")])
def session_command(
    context: Context,
    session_id: str,
    request: CommandRequest,
    x_presenter_token: Annotated[str | None, Header()] = None,
) -> SessionState:
    """Send a command and return the state once the session thread has applied it. Where
    writes need the API token (docs/api.md), so does this; in shared mode the presenter token
    must come in the ``X-Presenter-Token`` header too."""
    session = _session(context, session_id)
    if context.settings.shared and not same_token(x_presenter_token,
                                                  context.settings.presenter_token):
        raise HTTPException(403, "shared mode: only the presenter (X-Presenter-Token) may steer")
    try:
        return session.send(request.to_command()).result(timeout=COMMAND_TIMEOUT)
    except CancelledError:
        raise HTTPException(409, f"session {session_id!r} has closed") from None
    except TimeoutError:
        raise HTTPException(504, f"session {session_id!r} did not answer in time") from None


class DemoInfo(BaseModel):
    slug: str = Field(description="start it with /?demo=<slug>")
    label: str = Field(description="its button in the panel's Demos folder")
    text: str


class LessonInfo(BaseModel):
    name: str = Field(description="start it with /?lesson=<name>")
    label: str = Field(description="its button in the panel's Lessons folder")
    summary: str
    steps: int


class Teaching(BaseModel):
    demos: list[DemoInfo]
    lessons: list[LessonInfo]
    problems: list[str] = Field(description="lesson files that did not load, one line each")


@router.get("/teaching")
def teaching(context: Context) -> Teaching:
    """The demos and lessons the panel offers (the landing page's menus)."""
    storage = context.storage
    if storage is None:
        raise HTTPException(503, "the data folder is not open yet")
    lessons, problems = load_lessons((LESSONS_DIR, storage.root / "lessons"),
                                     all_world_names(storage), demo_policy_names())
    return Teaching(
        demos=[DemoInfo(slug=d.slug, label=d.label, text=d.text) for d in DEMOS],
        lessons=[LessonInfo(name=name, label=lesson_label(k + 1, lesson),
                            summary=lesson.summary, steps=len(lesson.steps))
                 for k, (name, lesson) in enumerate(lessons.items())],
        problems=problems)


@router.get("/jobs")
def jobs(context: Context) -> list[JobInfo]:
    return context.jobs.jobs()
