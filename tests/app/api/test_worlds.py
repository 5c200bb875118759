"""/api/worlds: list, read, create, replace, delete, schema; every error is a 4xx naming it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from sim.loading import list_worlds, parse_world
from tests.support.api import make_client, world_json


@pytest.fixture
def client(tmp_path: Path) -> TestClient:
    return make_client(tmp_path)


def test_list_has_the_built_in_worlds_then_the_user_ones(client: TestClient) -> None:
    listed = client.get("/api/worlds").json()
    assert [w["name"] for w in listed] == list_worlds()
    assert {w["origin"] for w in listed} == {"built-in"}
    assert client.post("/api/worlds", json=world_json("zz-mine")).status_code == 201
    assert client.post("/api/worlds", json=world_json("aa-mine")).status_code == 201
    listed = client.get("/api/worlds").json()
    assert [(w["name"], w["origin"]) for w in listed[-2:]] == [
        ("aa-mine", "user"), ("zz-mine", "user")]


def test_create_read_replace_delete(client: TestClient, tmp_path: Path) -> None:
    body = world_json("mine")
    created = client.post("/api/worlds", json=body)
    assert created.status_code == 201
    assert created.json() == {"name": "mine", "origin": "user", "url": "/api/worlds/mine",
                              "created": True}
    assert created.headers["location"] == "/api/worlds/mine"
    stored = tmp_path / "worlds" / "mine.json"
    assert parse_world(stored.read_bytes(), "stored") == parse_world(json.dumps(body).encode(), "b")
    got = client.get("/api/worlds/mine")
    assert got.status_code == 200
    assert parse_world(got.content, "got").name == "mine"

    body["description"] = "changed"
    replaced = client.put("/api/worlds/mine", json=body)
    assert replaced.status_code == 200 and replaced.json()["created"] is False
    assert client.get("/api/worlds/mine").json()["description"] == "changed"

    fresh = client.put("/api/worlds/other", json=world_json("other"))
    assert fresh.status_code == 201 and fresh.json()["created"] is True

    assert client.delete("/api/worlds/mine").status_code == 204
    assert not stored.exists()
    assert client.get("/api/worlds/mine").status_code == 404
    assert client.delete("/api/worlds/mine").status_code == 404


def test_a_built_in_world_reads_but_never_changes(client: TestClient) -> None:
    office = client.get("/api/worlds/office")
    assert office.status_code == 200
    assert office.json()["name"] == "office"
    before = (Path("worlds") / "office.json").read_bytes() if Path("worlds").is_dir() else None
    answer = client.put("/api/worlds/office", json=world_json("office"))
    assert answer.status_code == 403
    assert "built-in" in answer.json()["detail"]
    assert client.delete("/api/worlds/office").status_code == 403
    shadow = client.post("/api/worlds", json=world_json("office"))
    assert shadow.status_code == 409
    assert "built-in" in shadow.json()["detail"]
    if before is not None:
        assert (Path("worlds") / "office.json").read_bytes() == before


def test_an_invalid_world_is_422_with_the_field_path(client: TestClient, tmp_path: Path) -> None:
    body = world_json("broken")
    body["walls"][3]["end"] = [1e9, 0]
    answer = client.post("/api/worlds", json=body)
    assert answer.status_code == 422
    problems = answer.json()["problems"]
    assert problems[0]["location"].startswith("walls[3].end")
    assert "walls[3].end" in answer.json()["detail"]
    assert not (tmp_path / "worlds" / "broken.json").exists()

    body = world_json("geometry")
    body["walls"].append({"start": [1, 1], "end": [1, 1], "landmark": 999})
    answer = client.post("/api/worlds", json=body)
    assert answer.status_code == 422
    index = len(body["walls"]) - 1
    assert any(p["location"] == f"walls[{index}]" for p in answer.json()["problems"])


@pytest.mark.parametrize(
    "content",
    [b"", b"not json", b"[]", b"{\"name\": \"x\"}", b"\xff\xfe\x00", b"[" * 10_000,
     b'{"schema_version": 1, "schema_version": 1}', b"NaN", b"1e999"],
)
def test_bodies_that_are_not_worlds_are_422(client: TestClient, content: bytes) -> None:
    answer = client.post("/api/worlds", content=content,
                         headers={"content-type": "application/json"})
    assert answer.status_code == 422
    assert answer.json()["detail"]


def test_put_needs_the_same_name_in_url_and_body(client: TestClient) -> None:
    answer = client.put("/api/worlds/one", json=world_json("two"))
    assert answer.status_code == 422
    assert answer.json()["problems"][0]["location"] == "name"
    assert client.get("/api/worlds/two").status_code == 404


def test_names_taken_or_reserved(client: TestClient) -> None:
    assert client.post("/api/worlds", json=world_json("mine")).status_code == 201
    again = client.post("/api/worlds", json=world_json("mine"))
    assert again.status_code == 409 and "exists already" in again.json()["detail"]
    schema = client.post("/api/worlds", json=world_json("schema"))
    assert schema.status_code == 409 and "reserved" in schema.json()["detail"]
    for path in ("/api/worlds/con", "/api/policies/nul", "/api/runs/com1"):
        read = client.get(path)  # no file can have the name: not there, not a conflict
        assert read.status_code == 404 and "reserved" in read.json()["detail"], read.text


def test_schema_is_the_committed_one(client: TestClient) -> None:
    schema = client.get("/api/worlds/schema").json()
    assert schema == json.loads((Path(__file__).resolve().parents[3] / "sim" /
                                 "world.schema.json").read_text())


def test_a_world_body_over_the_limit_is_413_before_it_is_read(client: TestClient) -> None:
    big = b"{" + b" " * (6 * 1024 * 1024) + b"}"
    answer = client.post("/api/worlds", content=big)
    assert answer.status_code == 413
    assert "at most" in answer.json()["detail"]

    def chunks():  # no Content-Length: the streamed body is cut off at the limit
        for _ in range(7):
            yield b" " * (1024 * 1024)

    streamed = client.post("/api/worlds", content=chunks())
    assert streamed.status_code == 413


def test_a_damaged_stored_world_is_reported_not_crashed(client: TestClient,
                                                        tmp_path: Path) -> None:
    (tmp_path / "worlds").mkdir()
    (tmp_path / "worlds" / "hand-made.json").write_text("{oops")
    assert "hand-made" in [w["name"] for w in client.get("/api/worlds").json()]
    answer = client.get("/api/worlds/hand-made")
    assert answer.status_code == 409
    assert "no longer loads" in answer.json()["detail"]


def test_every_route_refuses_a_body_over_the_global_cap(client: TestClient) -> None:
    def chunks():
        for _ in range(70):
            yield bytes(1024 * 1024)

    for path in ("/api/sessions/x/commands", "/api/worlds"):
        answer = client.post(path, content=chunks(), headers={"content-type": "application/json"})
        assert answer.status_code == 413, (path, answer.text)
        assert "too large" in answer.json()["detail"]
    bad_length = client.post("/api/worlds", content=b"{}", headers={"content-length": "abc"})
    assert bad_length.status_code == 400
