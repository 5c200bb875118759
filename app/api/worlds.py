"""``/api/worlds``: the built-in worlds (read-only) and the users' own, and the world schema.

A world body is parsed and validated by :func:`sim.loading.parse_world`, the same code as
``rlpr-lab world validate``: an invalid world is a 422 whose ``problems`` name each field.
"""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Request, Response, status
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, Field

from app.api.deps import State, StorageDep, WriteAccess, name_check
from app.api.errors import ERROR_RESPONSES
from app.api.guard import media_type
from app.api.limits import read_body
from app.storage_entries import WorldEntry
from app.storage_rules import InvalidContent
from sim.loading import MAX_FILE_BYTES
from sim.world import Problem, World, world_schema_text

router = APIRouter(prefix="/api/worlds", tags=["worlds"], responses=ERROR_RESPONSES)

CheckedName = Annotated[str, Depends(name_check("world"))]
"""The ``{name}`` of the path, checked before any body is read."""
JsonBody = media_type("application/json", "world")
_WORLD_BODY: dict[str, Any] = {
    "requestBody": {
        "required": True,
        "description": f"A world (see GET /api/worlds/schema), at most {MAX_FILE_BYTES} bytes.",
        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/World"}}},
    }
}


class WorldSummary(BaseModel):
    name: str
    origin: Literal["built-in", "user"] = Field(
        description="built-in: shipped in worlds/, read-only; user: saved in the data folder."
    )
    url: str


class WorldSaved(WorldSummary):
    created: bool = Field(description="True when the name was new, false when replaced.")


def _summary(entry: WorldEntry) -> WorldSummary:
    return WorldSummary(name=entry.name, origin=entry.origin, url=f"/api/worlds/{entry.name}")


async def _world_body(request: Request, storage: StorageDep) -> World:
    data = await read_body(request, MAX_FILE_BYTES, "world")
    return await run_in_threadpool(storage.parse_world, data)


WorldBody = Annotated[World, Depends(_world_body)]


@router.get("")
def list_worlds(storage: StorageDep) -> list[WorldSummary]:
    """Every world: the built-in ones, then the users', each sorted by name."""
    return [_summary(entry) for entry in storage.list_worlds()]


@router.get("/schema")
def world_schema() -> dict[str, Any]:
    """The JSON schema of a world file (as in sim/world.schema.json)."""
    schema: dict[str, Any] = json.loads(world_schema_text())
    return schema


@router.get("/{name}", response_model=World)
def get_world(storage: StorageDep, name: CheckedName) -> World:
    """One world, as its JSON file holds it."""
    return storage.read_world(name)


@router.post("", status_code=status.HTTP_201_CREATED, dependencies=[WriteAccess, JsonBody],
             openapi_extra=_WORLD_BODY)
def create_world(state: State, world: WorldBody, response: Response) -> WorldSaved:
    """Save a new user world under its ``name``; 409 when the name is taken or built-in."""
    entry, _ = state.storage.save_world(world, create=True)
    state.worlds_changed()
    response.headers["Location"] = f"/api/worlds/{entry.name}"
    return WorldSaved(**_summary(entry).model_dump(), created=True)


@router.put("/{name}", dependencies=[WriteAccess, JsonBody], openapi_extra=_WORLD_BODY,
            responses={201: {"model": WorldSaved, "description": "created"}})
def put_world(state: State, name: CheckedName, world: WorldBody,
              response: Response) -> WorldSaved:
    """Create or replace the user world ``name`` (the body's ``name`` must match)."""
    if world.name != name:
        raise InvalidContent(
            f"world: name: expected {name!r} (the name in the URL), found {world.name!r}",
            [Problem("name", f"{name!r} (the name in the URL)", repr(world.name))])
    entry, created = state.storage.save_world(world, create=False)
    state.worlds_changed()
    if created:
        response.status_code = status.HTTP_201_CREATED
    return WorldSaved(**_summary(entry).model_dump(), created=created)


@router.delete("/{name}", status_code=status.HTTP_204_NO_CONTENT, dependencies=[WriteAccess])
def delete_world(state: State, name: CheckedName) -> None:
    """Delete a user world; 403 for a built-in one."""
    state.storage.delete_world(name)
    state.worlds_changed()
