"""What the data folder lists: a world, a policy or a training run as one entry."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from rlpr.training import TestBlock

Origin = Literal["built-in", "user"]
PolicyKind = Literal["policy", "rlpr-only"]


@dataclass(frozen=True)
class WorldEntry:
    name: str
    origin: Origin
    path: Path


@dataclass(frozen=True)
class PolicyEntry:
    name: str
    kind: PolicyKind | None  # None: the file no longer loads
    size_bytes: int
    modified: float  # POSIX seconds
    meta: dict[str, Any] = field(default_factory=dict)
    problem: str | None = None


@dataclass(frozen=True)
class RunEntry:
    name: str
    world: str | None
    summary: dict[str, Any]
    has_policy: bool
    modified: float


@dataclass(frozen=True)
class RunDetail:
    entry: RunEntry
    config: dict[str, Any]
    curves: list[TestBlock]
    problems: list[str]
