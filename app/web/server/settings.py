"""Settings of one web app instance (what ``rlpr-lab serve`` passes in)."""

from __future__ import annotations

import os
import secrets
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, field_validator

from rlpr.readings import DEFAULT_READING, READINGS


def _default_jobs() -> int:
    return max(1, os.cpu_count() or 1)


class WebSettings(BaseModel):
    """How the web app runs. Built by the CLI or by tests; never at import time."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    world: str = Field(
        "office", description="World name (worlds/<name>.json) or JSON path sessions start in."
    )
    reading: str = Field(
        DEFAULT_READING, description="The named reading (rlpr.readings.READINGS) new sessions "
        "simulate and learn under; the panel's Reading dropdown changes a session's."
    )
    host: str = Field("127.0.0.1", description="Interface of the public port.")
    port: int = Field(8000, ge=0, le=65535, description="Public port; 0 picks a free one.")
    data_dir: Path | None = Field(
        None, description="Where policies and runs are saved; None = nothing is saved."
    )
    shared: bool = Field(
        False, description="One presenter session shown to every tab, not one per tab."
    )
    presenter_token: str = Field(
        default_factory=lambda: secrets.token_urlsafe(8),
        description="Makes a tab the presenter in shared mode; REST commands need it then.",
    )
    api_token: str | None = Field(
        None, description="Bearer token that POST/PUT/DELETE under /api need; None: writes are "
        "open on a loopback host and refused on any other (rlpr-lab serve generates one then).",
    )
    max_jobs: int = Field(
        default_factory=_default_jobs, ge=1, le=256,
        description="Background jobs run at once (default: one per core).",
    )
    max_sessions: int = Field(
        64, ge=1, le=10_000, description="Most tabs with a session of their own at once "
        "(each runs a thread); a tab beyond it gets a notice instead.",
    )
    allowed_hosts: tuple[str, ...] = Field(
        (), description="Host names the server answers besides localhost, 127.0.0.1, [::1] "
        "and --host (a server on 0.0.0.0 or :: answers any); others get a 400 (DNS rebinding).",
    )
    frame_rate: float = Field(
        30.0, gt=0, le=60, description="Most visual frames a session sends per second."
    )
    seed: int = Field(0, ge=0, description="Seed of the first session; later ones count up.")
    tune_process: bool = Field(
        False, description="When the app starts serving, tune the process for it: pin it to "
        "one core (one process; the front of --workers stays free) and a 1 ms GIL switch "
        "interval (app.web.session.cores.tune_interpreter). `rlpr-lab serve` sets it; tests and "
        "embedding code that serve in a thread of their own process leave it off.",
    )
    workers: int = Field(
        1, ge=1, le=64, description="Processes the tabs' sessions are spread over (each with "
        "its own viser server) behind the one public port; 1 = everything in one process. "
        "Shared mode always runs in one process.",
    )

    @field_validator("reading")
    @classmethod
    def _known_reading(cls, name: str) -> str:
        if name not in READINGS:
            raise ValueError(f"unknown reading {name!r}: expected one of {', '.join(READINGS)}")
        return name
