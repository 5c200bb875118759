"""Writes need a token when the server is bound beyond loopback (or given --token); reads stay
open; the token is a Bearer header compared in constant time; the serve command prints it."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.api import is_loopback
from app.cli import main
from tests.support.api import make_client, world_json

TOKEN = "s3cret-token"


def _writes(client: TestClient, headers: Mapping[str, str | bytes]) -> list[int]:
    return [
        client.post("/api/worlds", json=world_json("a"), headers=headers).status_code,
        client.put("/api/worlds/b", json=world_json("b"), headers=headers).status_code,
        client.delete("/api/worlds/a", headers=headers).status_code,
        client.put("/api/policies/p", content=b"x", headers=headers).status_code,
        client.post("/api/policies/p", content=b"x", headers=headers).status_code,
        client.delete("/api/policies/p", headers=headers).status_code,
    ]


def test_loopback_without_a_token_writes_freely(tmp_path: Path) -> None:
    client = make_client(tmp_path)
    assert client.post("/api/worlds", json=world_json("a")).status_code == 201


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.20", "::", "classroom.example"])
def test_a_network_host_needs_the_token(tmp_path: Path, host: str) -> None:
    client = make_client(tmp_path, host=host, api_token=TOKEN)
    assert _writes(client, {}) == [401] * 6
    assert client.post("/api/worlds", json=world_json("a")).headers["www-authenticate"] == "Bearer"
    wrong = {"Authorization": "Bearer nope"}
    assert _writes(client, wrong) == [403] * 6
    assert _writes(client, {"Authorization": f"Basic {TOKEN}"}) == [401] * 6
    unicode = {"Authorization": "Bearer caf\u00e9".encode()}  # non-ASCII bytes
    assert _writes(client, unicode) == [403] * 6
    assert not (tmp_path / "worlds").exists()
    good = {"Authorization": f"Bearer {TOKEN}"}
    assert _writes(client, good) == [201, 201, 204, 422, 422, 404]
    reads = ("/api/worlds", "/api/worlds/b", "/api/policies", "/api/runs", "/api/worlds/schema")
    for path in reads:
        assert client.get(path).status_code == 200, path


def test_a_network_host_without_a_token_refuses_writes(tmp_path: Path) -> None:
    client = make_client(tmp_path, host="0.0.0.0")
    answer = client.post("/api/worlds", json=world_json("a"))
    assert answer.status_code == 403 and "--token" in answer.json()["detail"]
    assert client.get("/api/worlds").status_code == 200


def test_a_token_given_on_loopback_is_required_too(tmp_path: Path) -> None:
    client = make_client(tmp_path, api_token=TOKEN)
    assert client.post("/api/worlds", json=world_json("a")).status_code == 401


def test_the_token_check_comes_before_the_body_is_read(tmp_path: Path) -> None:
    client = make_client(tmp_path, host="0.0.0.0", api_token=TOKEN)

    def never():
        raise AssertionError("the body should not be read")
        yield b""

    assert client.put("/api/policies/p", content=never()).status_code == 401


@pytest.mark.parametrize(
    ("host", "loopback"),
    [("127.0.0.1", True), ("127.1.2.3", True), ("::1", True), ("[::1]", True),
     ("localhost", True), ("0.0.0.0", False), ("::", False), ("10.0.0.1", False),
     ("", False), ("example.org", False)],
)
def test_loopback_hosts(host: str, loopback: bool) -> None:
    assert is_loopback(host) is loopback


def test_serve_rejects_an_empty_token(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["serve", "--token", " ", "--no-browser", "--port", "0"]) == 2
    assert "--token" in capsys.readouterr().err


def test_serve_generates_and_prints_a_token_off_loopback(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    import uvicorn

    seen = {}

    def fake_run(self: uvicorn.Server, sockets: object = None) -> None:
        seen["token"] = self.config.app.state.api.token

    monkeypatch.setattr(uvicorn.Server, "run", fake_run)
    argv = ["serve", "--host", "0.0.0.0", "--port", "0", "--no-browser", "--data-dir",
            str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert seen["token"] and len(seen["token"]) >= 16
    assert f"Authorization: Bearer {seen['token']}" in out
    assert main([*argv[:1], "--port", "0", "--no-browser", "--data-dir", str(tmp_path)]) == 0
    assert seen["token"] is None
    assert "Bearer" not in capsys.readouterr().out
