"""Who may write, beyond the API's Bearer token (tests/app/api/test_api_security.py): the viewer's
websocket (Origin, token), the REST commands, the Host header (DNS rebinding), the media type
of writes (CSRF), the session cap; and the web "Load policy" refusing a policy that does not
fit the session, the shared storage and its policy listing cache, the health answer."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect
from viser import _messages as viser_messages

import app.storage as storage_module
from app.cli import main
from app.storage import Storage
from app.web import WebSettings, create_app
from app.web.panel.controller import SessionController, TrainingListener
from app.web.session.inbox import Step
from app.web.session.job_pool import JobPool
from app.web.session.session import Session
from app.web.session.world_view import load_world_view
from rlpr.policy import policy_bytes
from rlpr.qtable import table_from_rows
from rlpr.regions import num_bits
from tests.support.api import make_client, policy_file, world_json

TOKEN = "s3cret-token"
VISER = ["viser-v1.1.1"]


def wait_for(check: Callable[[], Any], what: str, timeout: float = 10.0) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = check()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture
def settings(tmp_path: Path) -> dict[str, Any]:
    """Extra settings of ``live``; a test parametrizes it indirectly to change them."""
    return {}


@pytest.fixture
def live(tmp_path: Path, settings: dict[str, Any]) -> Iterator[TestClient]:
    """The app with its lifespan (viser running)."""
    web = WebSettings(port=0, max_jobs=1, data_dir=tmp_path / "data", **settings)
    with TestClient(create_app(web)) as client:
        yield client


def with_settings(**values: Any) -> pytest.MarkDecorator:
    return pytest.mark.parametrize("settings", [values], ids=[",".join(values)])


def opens(client: TestClient, url: str = "/viewer", **headers: str) -> bool:
    """Whether the viewer websocket at ``url`` is accepted (and relays viser's first frame)."""
    try:
        with client.websocket_connect(url, subprotocols=VISER, headers=headers) as websocket:
            return len(websocket.receive_bytes()) > 0
    except WebSocketDisconnect as refused:
        assert refused.code == 1008, refused.code
        return False


@contextmanager
def tab(client: TestClient) -> Iterator[Any]:
    """A viewer websocket that viser takes for a tab (it starts one on the camera message)."""
    with client.websocket_connect("/viewer", subprotocols=VISER) as websocket:
        websocket.receive_bytes()
        websocket.send_bytes(msgspec.msgpack.encode(CAMERA.as_serializable_dict([])))
        yield websocket


CAMERA = viser_messages.ViewerCameraMessage(
    wxyz=(1.0, 0.0, 0.0, 0.0), position=(7.0, 5.0, 30.0), fov=0.5, near=0.01, far=1000.0,
    image_height=700, image_width=1000, look_at=(7.0, 5.0, 0.0), up_direction=(0.0, 1.0, 0.0))


# --- 1. the viewer websocket ----------------------------------------------------------------


def test_the_viewer_refuses_another_sites_page_on_loopback(live: TestClient) -> None:
    assert not opens(live, origin="http://evil.example")
    assert not opens(live, origin="http://127.0.0.1:9999")  # another port is another site
    assert not opens(live, origin="null")
    assert opens(live, origin="http://testserver")  # its own page
    assert opens(live)  # no Origin: a non-browser client on a loopback server


@with_settings(api_token=TOKEN)
def test_with_a_token_the_viewer_needs_it(live: TestClient) -> None:
    assert not opens(live)
    assert not opens(live, origin="http://testserver")
    assert not opens(live, "/viewer?token=wrong")
    assert opens(live, f"/viewer?token={TOKEN}")
    assert opens(live, authorization=f"Bearer {TOKEN}")
    assert not opens(live, f"/viewer?token={TOKEN}", origin="http://evil.example")


@with_settings(api_token=TOKEN)
def test_visiting_the_page_with_the_token_lets_the_browser_in(live: TestClient) -> None:
    for path in ("/", "/viewer/"):
        notice = live.get(path)
        assert notice.status_code == 401 and 'name="token"' in notice.text
        assert live.get(f"{path}?token=wrong").status_code == 403
    entered = live.get(f"/?token={TOKEN}", follow_redirects=False)
    assert entered.status_code == 303 and entered.headers["location"] == "/"
    cookie = entered.headers["set-cookie"].lower()
    assert "httponly" in cookie and "samesite=strict" in cookie
    assert 'src="/viewer/"' in live.get("/").text  # the cookie is kept by the client
    assert live.get("/viewer/").status_code == 200
    assert opens(live, origin="http://testserver")


def test_without_a_token_on_loopback_nothing_is_asked(live: TestClient) -> None:
    assert 'src="/viewer/"' in live.get("/").text
    assert live.get("/viewer/").status_code == 200


def test_a_network_host_without_a_token_keeps_the_viewer_closed(tmp_path: Path) -> None:
    settings = WebSettings(port=0, max_jobs=1, data_dir=tmp_path, host="0.0.0.0")
    with TestClient(create_app(settings)) as client:
        assert not opens(client)
        assert client.get("/").status_code == 401


# --- 1. REST commands, 2. Host, Content-Type, Origin ------------------------------------------


def test_commands_need_the_token_where_writes_do(tmp_path: Path) -> None:
    client = make_client(tmp_path, api_token=TOKEN)
    url = "/api/sessions/tab-1/commands"
    assert client.post(url, json={"command": "step"}).status_code == 401
    wrong = {"Authorization": "Bearer nope"}
    assert client.post(url, json={"command": "step"}, headers=wrong).status_code == 403
    good = {"Authorization": f"Bearer {TOKEN}"}
    answer = client.post(url, content=b'{"command": "step"}',
                         headers={**good, "Content-Type": "text/plain"})
    assert answer.status_code == 415


def test_commands_refuse_a_simple_cross_site_request(live: TestClient) -> None:
    with tab(live):
        (session,) = wait_for(lambda: live.get("/api/sessions").json(), "the tab's session")
        url = f"/api/sessions/{session['id']}/commands"
        body = b'{"command": "step", "count": 2}'
        assert live.post(url, content=body).status_code == 415  # a Blob without a type
        assert live.post(url, content=body, headers={"Content-Type": "text/plain"}
                         ).status_code == 415
        foreign = live.post(url, json={"command": "step"},
                            headers={"Origin": "http://evil.example"})
        assert foreign.status_code == 403 and "cross-site" in foreign.json()["detail"]
        assert live.get(f"/api/sessions/{session['id']}").json()["total_steps"] == 0
        assert live.post(url, json={"command": "step", "count": 2}).json()["total_steps"] == 2


@pytest.mark.parametrize(
    ("host", "served"),
    [("127.0.0.1:8000", True), ("localhost:8000", True), ("[::1]:8000", True),
     ("LOCALHOST", True), ("testserver", True), ("evil.example", False),
     ("evil.example:8000", False), ("127.0.0.1.evil.example", False), ("", False)],
)
def test_only_this_servers_names_are_answered(tmp_path: Path, host: str, served: bool) -> None:
    client = make_client(tmp_path)
    answer = client.get("/api/worlds", headers={"Host": host})
    assert (answer.status_code == 200) is served, answer.text
    if not served:
        assert answer.status_code == 400 and "not served" in answer.json()["detail"]
        written = client.post("/api/worlds", json=world_json("a"), headers={"Host": host})
        assert written.status_code == 400
        assert not (tmp_path / "worlds").exists()


def test_a_rebound_name_cannot_open_the_viewer(live: TestClient) -> None:
    assert not opens(live, host="evil.example:8000")


def test_configured_and_wildcard_hosts(tmp_path: Path) -> None:
    named = make_client(tmp_path, host="192.168.1.20", api_token=TOKEN,
                        allowed_hosts=("lab-pc.local",))
    for host, status in (("192.168.1.20:8000", 200), ("lab-pc.local:8000", 200),
                         ("other.example", 400)):
        assert named.get("/api/worlds", headers={"Host": host}).status_code == status, host
    everywhere = make_client(tmp_path, host="0.0.0.0", api_token=TOKEN)
    assert everywhere.get("/api/worlds", headers={"Host": "10.0.0.7:8000"}).status_code == 200


def test_writes_need_their_media_type(tmp_path: Path) -> None:
    client = TestClient(create_app(WebSettings(port=0, max_jobs=1, data_dir=tmp_path)))
    world = json.dumps(world_json("a")).encode()
    for content_type in ("text/plain", "application/x-www-form-urlencoded",
                         "multipart/form-data; boundary=x", None):
        headers = {} if content_type is None else {"Content-Type": content_type}
        answer = client.post("/api/worlds", content=world, headers=headers)
        assert answer.status_code == 415, (content_type, answer.text)
        assert "application/json" in answer.json()["detail"]
        put = client.put("/api/policies/p", content=policy_file(), headers=headers)
        assert put.status_code == 415 and "application/octet-stream" in put.json()["detail"]
    assert not (tmp_path / "worlds").exists() and not (tmp_path / "policies").exists()
    json_utf8 = {"Content-Type": "application/json; charset=utf-8"}
    assert client.post("/api/worlds", content=world, headers=json_utf8).status_code == 201
    npz = {"Content-Type": "application/octet-stream"}
    assert client.put("/api/policies/p", content=policy_file(), headers=npz).status_code == 201


def test_a_foreign_origin_cannot_write(tmp_path: Path) -> None:
    client = make_client(tmp_path)
    for origin in ("http://evil.example", "null", "http://testserver:1234"):
        answer = client.post("/api/worlds", json=world_json("a"), headers={"Origin": origin})
        assert answer.status_code == 403, origin
        assert "cross-site write refused" in answer.json()["detail"]
        deleted = client.delete("/api/policies/p", headers={"Origin": origin})
        assert deleted.status_code == 403
    assert not (tmp_path / "worlds").exists()
    own = client.post("/api/worlds", json=world_json("a"), headers={"Origin": "http://testserver"})
    assert own.status_code == 201
    assert client.get("/api/worlds", headers={"Origin": "http://evil.example"}).status_code == 200


# --- 1. the session cap ---------------------------------------------------------------------


class _Gui:
    def __init__(self) -> None:
        self.notes: list[str] = []

    def add_markdown(self, content: str, **_: Any) -> None:
        self.notes.append(content)


class _Client:
    client_id = 10_001

    def __init__(self) -> None:
        self.gui = _Gui()


@with_settings(max_sessions=1)
def test_tabs_beyond_the_cap_get_a_notice_not_a_session(live: TestClient) -> None:
    hub = live.app.state.context.hub  # type: ignore[attr-defined]
    with tab(live):
        wait_for(lambda: len(hub.sessions()) == 1, "the first tab's session")
        extra = _Client()
        hub.on_connect(extra)  # what viser calls for the next tab (set up in the hub's thread)
        wait_for(lambda: any("at most 1 sessions" in note for note in extra.gui.notes),
                 "the notice")
        assert len(hub.sessions()) == 1
        hub.on_disconnect(extra)
        with tab(live):
            server = live.app.state.context.viser_server  # type: ignore[attr-defined]
            wait_for(lambda: len(server.get_clients()) == 2, "the second tab")
            time.sleep(0.3)
            assert len(hub.sessions()) == 1
    wait_for(lambda: not hub.sessions(), "the sessions to close")


def test_the_default_cap_is_a_setting() -> None:
    assert WebSettings().max_sessions == 64


# --- 3. Load policy checks the policy against the session ------------------------------------


def _policy(rays: int = 7, actions: int = 3, variant: str = "eq1") -> bytes:
    rng = np.random.default_rng(1)
    codes = 1 << num_bits(variant)  # type: ignore[arg-type]
    keys = np.concatenate([rng.integers(-1, 5, (4, rays)),
                           rng.integers(0, codes, (4, 1))], axis=1).astype(np.int32)
    table = table_from_rows(keys, rng.normal(size=(4, actions)), np.zeros((codes, actions)))
    return policy_bytes(table, {"world": "office", "variant": variant, "grlpr": False,
                                "num_actions": actions})


@pytest.fixture
def controller(tmp_path: Path) -> Iterator[tuple[Session, SessionController]]:
    session = Session("ctl", load_world_view("office"), seed=3)
    session.start()
    pool = JobPool(1)
    yield session, SessionController(session, pool, tmp_path, TrainingListener())
    pool.close()
    session.close()


@pytest.mark.parametrize(("kind", "message"), [
    ("two_rays", "2 landmark scans, the session 7"),
    ("five_actions", "5 actions, the session 3"),
])
def test_loading_a_policy_that_does_not_fit_is_refused(
    controller: tuple[Session, SessionController], kind: str, message: str,
) -> None:
    session, control = controller
    data = _policy(rays=2) if kind == "two_rays" else _policy(actions=5)
    control.storage.save_policy("misfit", data, create=True)
    with pytest.raises(ValueError, match=message):
        control.load("misfit")
    state = session.send(Step(5)).result(10)
    assert state.total_steps == 5 and state.policy == "new learner"  # still alive, unchanged


def test_loading_a_policy_that_fits_still_works(
    controller: tuple[Session, SessionController],
) -> None:
    session, control = controller
    control.storage.save_policy("split", _policy(variant="split"), create=True)
    # its meta names no reading: it drives under the session's, and the label says so
    assert control.load("split") == (f"policy split (tabular); it names no reading, so it "
                                     f"drives under {session.state.reading}")
    assert session.state.variant == "split"


def test_a_policy_whose_meta_says_another_width_is_refused_before_loading(
    controller: tuple[Session, SessionController], monkeypatch: pytest.MonkeyPatch,
) -> None:
    _, control = controller
    control.storage.save_policy("ok", policy_file(), create=True)
    path = control.storage.find_policy("ok")
    meta = dict(control.storage.policy_entry("ok").meta, num_rays=10**9)
    with np.load(path) as data:
        arrays = {key: data[key] for key in data.files}
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(path, **arrays)  # an edited file: meta says another width
    import app.web.panel.controller as controller_module

    def never(*_: Any) -> None:
        raise AssertionError("should not be loaded")

    monkeypatch.setattr(controller_module, "load_any_policy", never)
    with pytest.raises(ValueError, match=r"meta\.num_rays: expected an integer 1 to 56, found "
                                         r"1000000000"):
        control.load("ok")
    meta["num_rays"] = 5  # a width that could be, but is not the table's (nor the session's)
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(path, **arrays)
    with pytest.raises(ValueError, match=r"meta\.num_rays is 5, but the table has 7"):
        control.load("ok")


# --- 4. one storage, the listing cache, the health answer -------------------------------------


def test_sessions_save_through_the_apis_storage(live: TestClient) -> None:
    hub = live.app.state.context.hub  # type: ignore[attr-defined]
    with tab(live):
        (session,) = wait_for(lambda: live.get("/api/sessions").json(), "the tab's session")
        controller = hub.controller(session["id"])
        assert controller.storage is live.app.state.api.storage  # type: ignore[attr-defined]


def test_the_policy_listing_loads_a_file_once_per_version(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
) -> None:
    loads: list[str] = []
    real = storage_module.load_policy_file

    def counting(path: Path) -> Any:
        loads.append(path.name)
        return real(path)

    monkeypatch.setattr(storage_module, "load_policy_file", counting)
    storage = Storage(tmp_path)
    storage.save_policy("a", policy_file(rows=2), create=True)
    storage.save_policy("b", policy_file(rows=3), create=True)
    loads.clear()
    for _ in range(3):
        assert [e.name for e in storage.list_policies()] == ["a", "b"]
    assert loads == []  # a save fills the cache with what it checked
    fresh = Storage(tmp_path)
    fresh.list_policies()
    fresh.list_policies()
    assert sorted(loads) == ["a.npz", "b.npz"]
    loads.clear()
    staged = tmp_path / "policies" / ".edit.tmp"
    staged.write_bytes(b"not a policy")
    os.replace(staged, tmp_path / "policies" / "b.npz")  # changed behind its back
    entries = {e.name: e for e in fresh.list_policies()}
    assert loads == ["b.npz"] and entries["b"].kind is None and entries["b"].problem
    (tmp_path / "policies" / "a.npz").unlink()
    assert [e.name for e in fresh.list_policies()] == ["b"]


def test_health_shows_no_filesystem_path(live: TestClient, tmp_path: Path) -> None:
    health = live.get("/api/health").json()
    assert health["world_source"] in ("office.json", "placeholder")
    assert "/" not in health["world_source"] and str(tmp_path) not in str(health)


# --- 5. one first_line, the CLI prints the viewer's token URL ---------------------------------


def test_first_line_lives_in_one_place() -> None:
    import app.commands.evaluate
    import app.web.panel.actions
    from app.errors import first_line

    assert first_line(ValueError("one\ntwo")) == "one"
    assert first_line(ValueError("")) == "ValueError"
    assert not hasattr(app.commands.evaluate, "_first_line")
    assert not hasattr(app.web.panel.actions, "_first_line")


def test_serve_prints_the_viewer_url_with_its_token(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path,
) -> None:
    import uvicorn

    monkeypatch.setattr(uvicorn.Server, "run", lambda self, sockets=None: None)
    argv = ["serve", "--port", "0", "--no-browser", "--token", "a b&c", "--data-dir",
            str(tmp_path)]
    assert main(argv) == 0
    assert "/?token=a%20b%26c" in capsys.readouterr().out
