"""Names are a safe pattern: path traversal, dots, slashes, unicode and overlong names are
4xx with a message, and nothing is written outside the data folder."""

from __future__ import annotations

from pathlib import Path
from urllib.parse import quote

import pytest
from fastapi.testclient import TestClient

from tests.support.api import make_client, policy_file, world_json

BAD_NAMES = [
    "..", ".", ".hidden", "a.b", "UPPER", "a b", "x" * 65, "-leading", "_leading",
    "caf\u00e9", "\u0430bc",  # Cyrillic a
    "ｏffice",  # full-width o
    "office\u200b",  # zero-width space
    "a\x00b", "a\\b", "a;b", "a%b", "~root", "con", "lpt1", "schema",
]
TRAVERSALS = [
    "..%2F..%2Fetc%2Fpasswd", "%2e%2e", "%2e%2e%2f%2e%2e", "..%5C..%5Cwindows", "%00",
    "%2F%2Fetc", "office%2F..", "a%252F..",
]


@pytest.fixture
def client(tmp_path: Path) -> TestClient:
    return make_client(tmp_path / "data")


def _url(name: str) -> str:
    """The name as one path segment; dots encoded, or the client would fold '..' away."""
    return quote(name, safe="").replace(".", "%2E")


def _assert_refused(answer_status: int, detail: object) -> None:
    assert 400 <= answer_status < 500
    assert isinstance(detail, str) and detail


@pytest.mark.parametrize(
    ("kind", "name"),
    [(kind, name) for kind in ("worlds", "policies", "runs") for name in BAD_NAMES
     if (kind, name) != ("worlds", "schema")],  # GET /api/worlds/schema is the world schema
)
def test_bad_names_are_refused_with_a_message(client: TestClient, kind: str, name: str) -> None:
    answer = client.get(f"/api/{kind}/{_url(name)}")
    _assert_refused(answer.status_code, answer.json()["detail"])
    if answer.status_code == 422:
        assert "expected 1 to 64 characters" in answer.json()["detail"]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_bad_names_are_never_written(client: TestClient, tmp_path: Path, name: str) -> None:
    answers = [
        client.put(f"/api/worlds/{_url(name)}", json=world_json(name)),
        client.post("/api/worlds", json=world_json(name)),
        client.put(f"/api/policies/{_url(name)}", content=policy_file()),
        client.post(f"/api/policies/{_url(name)}", content=policy_file()),
        client.delete(f"/api/worlds/{_url(name)}"),
        client.delete(f"/api/policies/{_url(name)}"),
    ]
    for answer in answers:
        _assert_refused(answer.status_code, answer.json()["detail"])
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert written == []


@pytest.mark.parametrize("raw", TRAVERSALS)
def test_encoded_traversals_stay_inside(client: TestClient, tmp_path: Path, raw: str) -> None:
    for method in ("GET", "PUT", "DELETE"):
        for kind in ("worlds", "policies", "runs"):
            answer = client.request(method, f"/api/{kind}/{raw}", content=policy_file())
            assert 400 <= answer.status_code < 500, (method, kind, raw, answer.status_code)
    assert [p for p in tmp_path.rglob("*") if p.is_file()] == []


def test_a_policy_outside_the_folder_is_not_reachable(client: TestClient,
                                                      tmp_path: Path) -> None:
    (tmp_path / "secret.npz").write_bytes(policy_file())
    (tmp_path / "data" / "policies").mkdir(parents=True)
    for raw in ("..%2Fsecret", "%2e%2e%2fsecret", "..\\secret"):
        assert client.get(f"/api/policies/{raw}").status_code in (404, 422)
