"""``/api/policies``: list, download, upload and delete policy files (``.npz``, no pickle).

An upload is size-capped (:data:`app.storage_rules.MAX_POLICY_UPLOAD`), written to a temporary
file and loaded there with ``allow_pickle=False`` (:func:`rlpr.policy.load_policy`, or
:func:`rlpr.policy.load_transferred` for an rlpr-only file); only a file that loads is kept.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Request, Response, status
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse
from pydantic import BaseModel, Field

from app.api.deps import StorageDep, WriteAccess, name_check
from app.api.errors import ERROR_RESPONSES
from app.api.guard import media_type
from app.api.limits import read_body
from app.storage_entries import PolicyEntry
from app.storage_rules import MAX_POLICY_UPLOAD, AlreadyExists

router = APIRouter(prefix="/api/policies", tags=["policies"], responses=ERROR_RESPONSES)

_NPZ = {"application/octet-stream": {"schema": {"type": "string", "format": "binary"}}}
_UPLOAD_BODY: dict[str, Any] = {
    "requestBody": {
        "required": True,
        "description": f"A policy.npz as written by rlpr-lab train or transfer, at most "
        f"{MAX_POLICY_UPLOAD} bytes.",
        "content": _NPZ,
    }
}


CheckedName = Annotated[str, Depends(name_check("policy", "<name>.npz"))]
NpzBody = media_type("application/octet-stream", "policy upload")


class PolicyInfo(BaseModel):
    name: str
    kind: Literal["policy", "rlpr-only"] | None = Field(
        description="policy: a learned Q table; rlpr-only: a transferred policy over psi_r; "
        "null: the stored file no longer loads (see problem)."
    )
    size_bytes: int
    modified: datetime
    world: str | None = Field(None, description="The world it was learned in (meta.world).")
    variant: str | None = None
    grlpr: bool | None = None
    num_actions: int | None = None
    episodes: int | None = None
    problem: str | None = None
    url: str


class PolicySaved(PolicyInfo):
    created: bool = Field(description="True when the name was new, false when replaced.")


def _text(value: object) -> str | None:
    return value[:200] if isinstance(value, str) else None


def _int(value: object) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _info(entry: PolicyEntry) -> PolicyInfo:
    meta = entry.meta  # from the file: anything may be in it, so every field is checked
    grlpr = meta.get("grlpr")
    modified = entry.modified if math.isfinite(entry.modified) else 0.0
    return PolicyInfo(
        name=entry.name, kind=entry.kind, size_bytes=entry.size_bytes,
        modified=datetime.fromtimestamp(modified, UTC), world=_text(meta.get("world")),
        variant=_text(meta.get("variant")), grlpr=grlpr if isinstance(grlpr, bool) else None,
        num_actions=_int(meta.get("num_actions")), episodes=_int(meta.get("episodes")),
        problem=entry.problem, url=f"/api/policies/{entry.name}",
    )


@router.get("")
def list_policies(storage: StorageDep) -> list[PolicyInfo]:
    """Every stored policy, sorted by name."""
    return [_info(entry) for entry in storage.list_policies()]


@router.get("/{name}", response_class=FileResponse,
            responses={200: {"content": _NPZ, "description": "the policy file"}})
def download_policy(storage: StorageDep, name: CheckedName) -> FileResponse:
    """The policy file itself (``<name>.npz``)."""
    path = storage.policy_to_read(name)
    return FileResponse(path, media_type="application/octet-stream", filename=f"{name}.npz")


@router.get("/{name}/info")
def policy_info(storage: StorageDep, name: CheckedName) -> PolicyInfo:
    """What the policy is: kind, world, variant, size."""
    return _info(storage.policy_entry(name))


async def _save(storage: StorageDep, name: str, request: Request, create: bool,
                response: Response) -> PolicySaved:
    if create and storage.has_policy(name):  # say so before reading 64 MiB
        raise AlreadyExists(f"policy {name!r} exists already; PUT replaces it")
    data = await read_body(request, MAX_POLICY_UPLOAD, f"policy {name!r}")
    entry, created = await run_in_threadpool(storage.save_policy, name, data, create=create)
    response.status_code = status.HTTP_201_CREATED if created else status.HTTP_200_OK
    if created:
        response.headers["Location"] = f"/api/policies/{name}"
    return PolicySaved(**_info(entry).model_dump(), created=created)


@router.post("/{name}", status_code=status.HTTP_201_CREATED,
             dependencies=[WriteAccess, NpzBody],
             openapi_extra=_UPLOAD_BODY)
async def upload_policy(storage: StorageDep, name: CheckedName, request: Request,
                        response: Response) -> PolicySaved:
    """Upload a new policy; 409 when the name is taken, 422 when the file does not load."""
    return await _save(storage, name, request, True, response)


@router.put("/{name}", dependencies=[WriteAccess, NpzBody], openapi_extra=_UPLOAD_BODY,
            responses={201: {"model": PolicySaved, "description": "created"}})
async def put_policy(storage: StorageDep, name: CheckedName, request: Request,
                     response: Response) -> PolicySaved:
    """Upload a policy, replacing one of the same name."""
    return await _save(storage, name, request, False, response)


@router.delete("/{name}", status_code=status.HTTP_204_NO_CONTENT, dependencies=[WriteAccess])
def delete_policy(storage: StorageDep, name: CheckedName) -> None:
    storage.delete_policy(name)
