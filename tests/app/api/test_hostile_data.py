"""What the data folder holds by hand, seen through REST (findings of a review): a broken
file is named by its folder in the data folder, never by the server's absolute path; a
symbolic link there is never read or sent; a world's prose holds no control characters."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from tests.support.api import make_client, world_json

DEMO = Path(__file__).resolve().parents[3] / "demos" / "office-grlpr.npz"


@pytest.fixture
def client(tmp_path: Path) -> TestClient:
    return make_client(tmp_path)


def test_a_broken_file_is_named_without_the_servers_folders(
        client: TestClient, tmp_path: Path) -> None:
    (tmp_path / "worlds").mkdir(exist_ok=True)
    (tmp_path / "worlds" / "broken.json").write_text("{bad")
    (tmp_path / "policies").mkdir(exist_ok=True)
    (tmp_path / "policies" / "broken.npz").write_bytes(b"not an archive")
    answer = client.get("/api/worlds/broken")
    assert answer.status_code == 409
    assert "worlds/broken.json" in answer.text and str(tmp_path) not in answer.text
    listed = {p["name"]: p for p in client.get("/api/policies").json()}
    problem = listed["broken"]["problem"]
    assert "policies/broken.npz" in problem and str(tmp_path) not in problem, problem


def test_a_symbolic_link_in_the_data_folder_is_never_read_or_sent(
        client: TestClient, tmp_path: Path) -> None:
    secret = tmp_path / "secret.txt"
    secret.write_text("not for students\n")
    outside_policy = tmp_path / "elsewhere.npz"
    outside_policy.write_bytes(DEMO.read_bytes())
    (tmp_path / "policies").mkdir(exist_ok=True)
    (tmp_path / "policies" / "leak.npz").symlink_to(secret)
    (tmp_path / "policies" / "real.npz").symlink_to(outside_policy)  # a real policy, too
    (tmp_path / "worlds").mkdir(exist_ok=True)
    (tmp_path / "worlds" / "leak.json").symlink_to(secret)
    for name in ("leak", "real"):
        answer = client.get(f"/api/policies/{name}")
        assert answer.status_code == 409, answer.text
        assert "symbolic link" in answer.json()["detail"]
        assert "not for students" not in answer.text
    listed = {p["name"]: p for p in client.get("/api/policies").json()}
    assert "symbolic link" in listed["real"]["problem"] and listed["real"]["kind"] is None
    answer = client.get("/api/worlds/leak")
    assert answer.status_code == 409 and "symbolic link" in answer.json()["detail"]
    assert client.delete("/api/policies/leak").status_code == 204  # the link, not its target
    assert secret.read_text() == "not for students\n"


@pytest.mark.parametrize("char", ["\u0000", "\u001b", "\u202e", "\u2066"])
def test_a_worlds_description_refuses_control_characters(client: TestClient, char: str) -> None:
    world = world_json("prose")
    world["description"] = f"a{char}b"
    answer = client.put("/api/worlds/prose", content=json.dumps(world),
                        headers={"content-type": "application/json"})
    assert answer.status_code == 422, answer.text
    assert "description" in answer.text and f"U+{ord(char):04X}" in answer.text
    world["description"] = "two lines\nand\ta tab"
    assert client.put("/api/worlds/prose", json=world).status_code in (200, 201)


def test_a_runs_broken_files_are_each_named_in_its_problems(
        client: TestClient, tmp_path: Path) -> None:
    run = tmp_path / "runs" / "edited"
    run.mkdir(parents=True)
    (run / "config.json").write_text("[1, 2]")
    (run / "summary.json").write_text("{nope")
    (run / "curves.csv").write_text("when,what\n1,2\n")
    answer = client.get("/api/runs/edited")
    assert answer.status_code == 200, answer.text
    problems = answer.json()["problems"]
    assert "curves.csv does not read: it has no column 'episode'" in problems, problems
    assert any(p.startswith("config.json does not read") for p in problems), problems
    assert any(p.startswith("summary.json does not read") for p in problems), problems

