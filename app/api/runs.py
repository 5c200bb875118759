"""``/api/runs``: training runs in the data folder (``runs/<name>/``, as ``rlpr-lab train
--out DATA_DIR/runs/<name>`` writes them), with their summaries and learning curves."""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from datetime import UTC, datetime
from typing import Annotated, Any

from fastapi import APIRouter, Depends
from pydantic import BaseModel, Field

from app.api.deps import StorageDep, name_check
from app.api.errors import ERROR_RESPONSES
from app.storage_entries import RunEntry

router = APIRouter(prefix="/api/runs", tags=["runs"], responses=ERROR_RESPONSES)

CheckedName = Annotated[str, Depends(name_check("run"))]


class RunInfo(BaseModel):
    """A run and its headline numbers (from summary.json; null until the run has finished)."""

    name: str
    world: str | None
    has_policy: bool = Field(description="Whether runs/<name>/policy.npz exists.")
    modified: datetime
    episodes: int | None = None
    steps: int | None = None
    observations: int | None = None
    seconds: float | None = None
    final_success_rate: float | None = Field(None, description="Mean of the last 10 test blocks.")
    final_collision_rate: float | None = None
    final_timeout_rate: float | None = None


class CurveRow(BaseModel):
    """One test block of the learning curve (a row of curves.csv)."""

    episode: int
    success_rate: float
    collision_rate: float
    timeout_rate: float
    mean_steps: float
    train_success_rate: float
    observations: int
    seconds: float


class RunDetail(RunInfo):
    config: dict[str, Any] = Field(description="config.json: the world, TrainConfig, init_from.")
    curves: list[CurveRow]
    problems: list[str] = Field(description="What could not be read (e.g. a damaged curves.csv).")


def _number(value: object) -> float | None:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    return float(value) if ok else None  # type: ignore[arg-type]


def _count(value: object) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _info(entry: RunEntry) -> RunInfo:
    s = entry.summary  # from a file: every field is checked
    return RunInfo(
        name=entry.name, world=entry.world[:200] if entry.world else None,
        has_policy=entry.has_policy, modified=datetime.fromtimestamp(entry.modified, UTC),
        episodes=_count(s.get("episodes")), steps=_count(s.get("steps")),
        observations=_count(s.get("observations")), seconds=_number(s.get("seconds")),
        final_success_rate=_number(s.get("final_success_rate")),
        final_collision_rate=_number(s.get("final_collision_rate")),
        final_timeout_rate=_number(s.get("final_timeout_rate")),
    )


@router.get("")
def list_runs(storage: StorageDep) -> list[RunInfo]:
    """Every training run in the data folder, sorted by name."""
    return [_info(entry) for entry in storage.list_runs()]


@router.get("/{name}")
def get_run(storage: StorageDep, name: CheckedName) -> RunDetail:
    """One run: its summary, its configuration and its learning curve as JSON rows."""
    detail = storage.read_run(name)
    rows = [asdict(block) for block in detail.curves]
    finite = [row for row in rows if all(math.isfinite(v) for v in row.values())]
    problems = list(detail.problems)
    if len(finite) < len(rows):
        left_out = len(rows) - len(finite)
        problems.append(f"curves.csv: {left_out} rows with non-finite values left out")
    return RunDetail(
        **_info(detail.entry).model_dump(), config=_json_safe(detail.config),
        curves=[CurveRow(**row) for row in finite], problems=problems,
    )


def _json_safe(config: dict[str, Any]) -> dict[str, Any]:
    """config.json as read, without NaN/Infinity (json.loads accepts them; JSON does not)."""
    try:
        text = json.dumps(config, allow_nan=False)
    except (ValueError, RecursionError):
        return {}
    safe: dict[str, Any] = json.loads(text)
    return safe
