"""The app on one port without a browser: REST API, docs, landing page, viewer proxy, CLI."""

from __future__ import annotations

import asyncio
import logging
import socket
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.cli import main
from app.web import WebSettings, create_app
from app.web.server.viewer import with_viewer_hooks

TOKEN = "let-me-present"


@pytest.fixture
def client() -> Iterator[TestClient]:
    with TestClient(create_app(WebSettings(port=0, max_jobs=1))) as client:
        yield client


@pytest.fixture
def shared_client() -> Iterator[TestClient]:
    settings = WebSettings(port=0, shared=True, presenter_token=TOKEN, max_jobs=1)
    with TestClient(create_app(settings)) as client:
        yield client


def test_health_and_worlds(client: TestClient) -> None:
    health = client.get("/api/health").json()
    assert health["status"] == "ok"
    head = client.head("/api/health")  # uptime probes ask with HEAD: it was a 405
    assert head.status_code == 200 and head.content == b""
    assert health["world"] == "office"
    assert health["viser_version"] == "1.1.1"
    assert health["sessions"] == 0
    names = [w["name"] for w in client.get("/api/worlds").json()]
    assert "office" in names


def test_sessions_start_empty_and_unknown_ones_are_404(client: TestClient) -> None:
    assert client.get("/api/sessions").json() == []
    assert client.get("/api/sessions/tab-99").status_code == 404
    response = client.post("/api/sessions/tab-99/commands", json={"command": "step"})
    assert response.status_code == 404


def test_an_unknown_session_is_named_shortly(client: TestClient) -> None:
    """A 10,000-character id was echoed whole: a 10 kB answer."""
    answer = client.get("/api/sessions/" + "x" * 10_000)
    assert answer.status_code == 404 and len(answer.text) < 300, answer.text[:300]
    assert "GET /api/sessions lists them" in answer.json()["detail"]


def test_bad_commands_are_422(shared_client: TestClient) -> None:
    bad = [{"command": "fly"}, {"command": "step", "count": 0}, {"command": "step", "count": 10**6}]
    for body in bad:
        response = shared_client.post(
            "/api/sessions/shared/commands", json=body, headers={"X-Presenter-Token": TOKEN}
        )
        assert response.status_code == 422, body


@pytest.mark.parametrize(("body", "field"), [
    ('{"command": "speed", "steps_per_second": NaN}', "steps_per_second"),
    ('{"command": "speed", "steps_per_second": -Infinity}', "steps_per_second"),
    ('{"command": "step", "count": Infinity}', "count"),
    ('{"command": "step", "count": 1e999}', "count"),
    ('{"command": "step", "cout": 3}', "cout"),
    ('{"command": "step", "count": "3"}', "count"),  # took 3 steps
    ('{"command": "step", "count": true}', "count"),  # took 1 step
    ('{"command": "speed", "steps_per_second": 1e-300}', "steps_per_second"),  # 0.1, silently
])
def test_a_bad_number_or_a_misspelt_field_is_a_422_naming_it(
        shared_client: TestClient, body: str, field: str, caplog: pytest.LogCaptureFixture) -> None:
    """Python's JSON parser takes NaN and Infinity; FastAPI's own 422 then failed to encode
    them and answered 500 (with two tracebacks in the log). A misspelt field took its default."""
    with caplog.at_level(logging.ERROR):
        response = shared_client.post(
            "/api/sessions/shared/commands", content=body,
            headers={"Content-Type": "application/json", "X-Presenter-Token": TOKEN})
    assert response.status_code == 422, response.text
    answer = response.json()
    assert answer["detail"].startswith(f"{field}: "), answer
    assert answer["problems"][0]["location"] == field
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert shared_client.get("/api/sessions/shared").json()["total_steps"] == 0


def test_a_body_that_does_not_parse_says_why(shared_client: TestClient) -> None:
    headers = {"Content-Type": "application/json", "X-Presenter-Token": TOKEN}
    url = "/api/sessions/shared/commands"
    huge = shared_client.post(url, content='{"command": "step", "count": ' + "9" * 5000 + "}",
                              headers=headers)
    assert huge.status_code == 400 and "digits" in huge.json()["detail"]
    bytes_ = shared_client.post(url, content=b'{"command": "st\xffep"}', headers=headers)
    assert bytes_.status_code == 400 and "utf-8" in bytes_.json()["detail"]
    cut = shared_client.post(url, content="{", headers=headers)  # was a 422 found "{}" at "[1]"
    assert cut.status_code == 400, cut.text
    answer = cut.json()
    assert answer["detail"].startswith("body: expected JSON, found text that is not JSON (")
    assert "property name" in answer["detail"] and answer["problems"][0]["location"] == "body"


def test_what_was_sent_is_quoted_as_json_writes_it(shared_client: TestClient) -> None:
    headers = {"X-Presenter-Token": TOKEN}
    url = "/api/sessions/shared/commands"
    fly = shared_client.post(url, json={"command": "fly"}, headers=headers).json()
    assert fly["problems"][0]["found"] == '"fly"', fly
    none = shared_client.post(url, json={"command": "step", "count": None}, headers=headers)
    assert none.json()["problems"][0]["found"] == "null", none.text


def test_a_non_ascii_presenter_token_is_refused_not_an_error(shared_client: TestClient) -> None:
    """``secrets.compare_digest`` raises on non-ASCII text: it answered 500."""
    for token in ("ünicode", "x" * 300 + "é"):
        refused = shared_client.post("/api/sessions/shared/commands", json={"command": "step"},
                                     headers={"X-Presenter-Token": token.encode()})
        assert refused.status_code == 403, refused.text


def test_a_client_leaving_mid_upload_is_no_error(client: TestClient,
                                                 caplog: pytest.LogCaptureFixture) -> None:
    """A body cut off by the client (curl -m, Ctrl+C during an upload): nothing kept, nothing
    logged as an error (it logged ~130 lines of two tracebacks)."""
    app = client.app
    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "POST",
             "scheme": "http", "path": "/api/worlds", "raw_path": b"/api/worlds",
             "query_string": b"", "root_path": "", "client": ("127.0.0.1", 5000),
             "server": ("127.0.0.1", 80),
             "headers": [(b"host", b"127.0.0.1"), (b"content-type", b"application/json"),
                         (b"content-length", b"1000")]}
    parts = [{"type": "http.request", "body": b'{"name": "cut', "more_body": True},
             {"type": "http.disconnect"}]

    async def receive() -> dict[str, object]:
        return parts.pop(0) if parts else {"type": "http.disconnect"}

    async def send(_message: object) -> None:
        pass

    with caplog.at_level(logging.ERROR):
        asyncio.run(app(scope, receive, send))  # type: ignore[arg-type]
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert "cut" not in [w["name"] for w in client.get("/api/worlds").json()]


def test_shared_mode_needs_the_presenter_token(shared_client: TestClient) -> None:
    (session,) = shared_client.get("/api/sessions").json()
    assert session["id"] == "shared"
    url = "/api/sessions/shared/commands"
    assert shared_client.post(url, json={"command": "step"}).status_code == 403
    denied = shared_client.post(url, json={"command": "step"}, headers={"X-Presenter-Token": "x"})
    assert denied.status_code == 403
    body = {"command": "step", "count": 4}
    state = shared_client.post(url, json=body, headers={"X-Presenter-Token": TOKEN}).json()
    assert state["total_steps"] == 4
    assert shared_client.get("/api/sessions/shared").json()["total_steps"] == 4


def test_jobs_list_starts_empty(client: TestClient) -> None:
    assert client.get("/api/jobs").json() == []


def test_landing_page_docs_and_viewer_are_served(client: TestClient) -> None:
    landing = client.get("/")
    assert landing.status_code == 200
    assert 'src="/viewer/"' in landing.text
    assert client.get("/static/app.css").status_code == 200
    assert client.get("/docs").status_code == 200
    paths = client.get("/openapi.json").json()["paths"]
    assert {"/api/health", "/api/worlds", "/api/sessions"} <= set(paths)
    viewer = client.get("/viewer/")
    assert viewer.status_code == 200
    assert "<title>Viser</title>" in viewer.text
    assert client.get("/viewer", follow_redirects=False).headers["location"] == "/viewer/"


def test_viewer_websocket_is_proxied_with_the_viser_subprotocol(client: TestClient) -> None:
    with client.websocket_connect("/viewer", subprotocols=["viser-v1.1.1"]) as websocket:
        assert websocket.accepted_subprotocol == "viser-v1.1.1"
        first = websocket.receive_bytes()  # viser's first message (msgpack)
        assert len(first) > 0


def test_a_wrong_viser_version_is_refused_by_viser_through_the_proxy(client: TestClient) -> None:
    with (
        client.websocket_connect("/viewer", subprotocols=["viser-v0.0.1"]) as websocket,
        pytest.raises(WebSocketDisconnect) as closed,
    ):
        while True:
            websocket.receive_bytes()
    assert closed.value.code == 1002


def test_serve_with_a_bad_world_is_a_user_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["serve", "--world", "no-such-world", "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rlpr-lab: error: --world no-such-world:")
    assert "Traceback" not in err


def test_serve_on_a_taken_port_is_a_user_error(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        assert main(["serve", "--port", str(port), "--no-browser"]) == 2
    assert f"cannot listen on 127.0.0.1:{port}" in capsys.readouterr().err


def test_the_viewer_page_runs_our_hooks_before_viser(client: TestClient) -> None:
    page = client.get("/viewer/").text
    hooks = page.index("window.rlprViewer")
    assert hooks < page.index("<script", page.index("</script>", hooks))  # viser's come after
    assert with_viewer_hooks(b"<html><head><title>x</title>", b"go()") == (
        b"<html><head><script>go()</script><title>x</title>")
    with pytest.raises(ValueError, match="no <head>"):
        with_viewer_hooks(b"<html><body></body></html>", b"go()")


def test_the_viewer_page_is_cached_by_the_browser(client: TestClient) -> None:
    # issue 13: the ~800 kB viser client is sent once; a second visit is 304 Not Modified
    first = client.get("/viewer/", headers={"Accept-Encoding": "gzip"})
    assert first.status_code == 200 and first.headers["content-encoding"] == "gzip"
    assert first.headers["cache-control"] == "no-cache"
    etag = first.headers["etag"]
    assert etag.startswith('"viser-1.1.1-')
    again = client.get("/viewer/", headers={"If-None-Match": etag})
    assert again.status_code == 304 and again.content == b""
    assert client.get("/viewer/", headers={"If-None-Match": '"other"'}).status_code == 200
