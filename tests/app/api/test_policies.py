"""/api/policies: list, download, upload (size-capped, validated, never kept when invalid),
delete; rlpr-only files too; nothing that does not load as a policy survives an upload."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.storage_rules import MAX_POLICY_UPLOAD
from rlpr.policy import load_policy
from tests.support.api import make_client, npz, policy_file, transferred_file


@pytest.fixture
def client(tmp_path: Path) -> TestClient:
    return make_client(tmp_path)


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []


def test_upload_list_download_delete(client: TestClient, tmp_path: Path) -> None:
    data = policy_file(rows=5)
    created = client.post("/api/policies/p1", content=data)
    assert created.status_code == 201, created.text
    info = created.json()
    assert (info["name"], info["kind"], info["world"], info["created"]) == (
        "p1", "policy", "office", True)
    assert info["size_bytes"] == len(data)
    assert created.headers["location"] == "/api/policies/p1"
    assert [p["name"] for p in client.get("/api/policies").json()] == ["p1"]
    got = client.get("/api/policies/p1")
    assert got.status_code == 200 and got.content == data
    assert got.headers["content-type"] == "application/octet-stream"
    assert load_policy(tmp_path / "policies" / "p1.npz").table.num_rows == 5
    assert client.get("/api/policies/p1/info").json()["kind"] == "policy"

    again = client.post("/api/policies/p1", content=data)
    assert again.status_code == 409
    replaced = client.put("/api/policies/p1", content=policy_file(rows=2, seed=1))
    assert replaced.status_code == 200 and replaced.json()["created"] is False
    assert load_policy(tmp_path / "policies" / "p1.npz").table.num_rows == 2

    assert client.delete("/api/policies/p1").status_code == 204
    assert client.get("/api/policies/p1").status_code == 404
    assert client.delete("/api/policies/p1").status_code == 404
    assert _files(tmp_path / "policies") == []


def test_an_rlpr_only_policy_uploads_too(client: TestClient) -> None:
    answer = client.put("/api/policies/moved", content=transferred_file())
    assert answer.status_code == 201, answer.text
    assert answer.json()["kind"] == "rlpr-only"


def _zip_with(member: str, payload: bytes, compress: int = zipfile.ZIP_DEFLATED) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compress) as archive:
        archive.writestr(member, payload)
    return buffer.getvalue()


def _corrupt_deflate() -> bytes:
    """A valid policy whose deflated 'q' member has its bytes flipped (zlib.error, CRC)."""
    data = bytearray(policy_file(rows=50))
    start = data.find(b"q.npy") + 40
    for i in range(start, start + 30):
        data[i] ^= 0x5A
    return bytes(data)


def _bomb() -> bytes:
    """One member that unpacks to 300 MiB of zeros (a decompression bomb)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive, \
            archive.open("q.npy", "w", force_zip64=True) as member:
        block = bytes(1024 * 1024)
        for _ in range(300):
            member.write(block)
    return buffer.getvalue()


def _npy(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, array)
    return buffer.getvalue()


def _object_header() -> bytes:
    """The .npy header of an object array: only pickle could load what follows it."""
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buffer, {"descr": "|O", "fortran_order": False, "shape": (1,)})
    return buffer.getvalue()


BAD_UPLOADS = {
    "empty": b"",
    "text": b"hello",
    "npy_not_npz": _npy(np.zeros(3)),
    "pickle": b"cos\nsystem\n(S'echo hi'\ntR.",
    "zip_of_text": _zip_with("readme.txt", b"hi"),
    "object_array": _zip_with("format.npy", _object_header() + b"pickled bytes would follow"),
    "wrong_format": npz(format=np.array("something/9"), meta=np.array("{}")),
    "meta_not_json": npz(format=np.array("rlpr-lab-policy/1"), meta=np.array("{oops")),
    "missing_arrays": npz(format=np.array("rlpr-lab-policy/1"), meta=np.array("{}")),
    "nan_q": npz(format=np.array("rlpr-lab-policy/1"), meta=np.array("{}"),
                 obs_landmarks=np.zeros((1, 7), np.int32), obs_rlpr=np.zeros(1, np.int32),
                 q=np.full((1, 3), np.nan), coarse=np.zeros((2048, 3))),
    "bad_rlpr_only": npz(format=np.array("rlpr-lab-policy/1"),
                         meta=np.array('{"kind": "rlpr-only"}'), q_rlpr=np.zeros((3, 3)),
                         support=np.zeros(3, np.int64)),
    "truncated": policy_file(rows=20)[:-100],
    "corrupt_deflate": _corrupt_deflate(),
    "stored_bz2": _zip_with("q.npy", b"x" * 100, zipfile.ZIP_BZIP2),
    "bomb": _bomb(),
}


@pytest.mark.parametrize("case", sorted(BAD_UPLOADS))
def test_bad_uploads_are_422_and_never_kept(client: TestClient, tmp_path: Path,
                                            case: str) -> None:
    answer = client.put("/api/policies/bad", content=BAD_UPLOADS[case])
    assert answer.status_code == 422, (case, answer.status_code, answer.text)
    detail = answer.json()["detail"]
    assert detail.startswith("policy 'bad'"), detail
    assert ".tmp" not in detail and str(tmp_path) not in detail  # no temp paths leak
    assert _files(tmp_path / "policies") == []


def test_an_invalid_upload_leaves_the_old_policy(client: TestClient, tmp_path: Path) -> None:
    good = policy_file(rows=4)
    assert client.put("/api/policies/keep", content=good).status_code == 201
    assert client.put("/api/policies/keep", content=b"garbage").status_code == 422
    assert client.get("/api/policies/keep").content == good
    assert _files(tmp_path / "policies") == ["keep.npz"]


def test_uploads_over_the_cap_are_413(client: TestClient, tmp_path: Path) -> None:
    declared = client.put("/api/policies/big", content=b"x",
                          headers={"content-length": str(MAX_POLICY_UPLOAD + 1)})
    assert declared.status_code in (400, 413)  # the client cannot send a lying length cleanly

    def chunks():
        for _ in range(MAX_POLICY_UPLOAD // (4 * 1024 * 1024) + 2):
            yield bytes(4 * 1024 * 1024)

    streamed = client.put("/api/policies/big", content=chunks())
    assert streamed.status_code == 413
    assert "at most" in streamed.json()["detail"]
    assert _files(tmp_path / "policies") == []


def test_a_post_onto_an_existing_name_is_409_before_the_body(client: TestClient) -> None:
    assert client.put("/api/policies/taken", content=policy_file()).status_code == 201

    def never():
        raise AssertionError("the body should not be read")
        yield b""

    assert client.post("/api/policies/taken", content=never()).status_code == 409


def test_a_damaged_stored_policy_is_listed_with_its_problem(client: TestClient,
                                                            tmp_path: Path) -> None:
    (tmp_path / "policies").mkdir()
    (tmp_path / "policies" / "hand.npz").write_bytes(b"not a zip")
    (listed,) = client.get("/api/policies").json()
    assert listed["kind"] is None and "npz" in listed["problem"]
    assert client.get("/api/policies/hand").status_code == 200  # the bytes are still there


def test_odd_meta_values_never_break_the_listing(client: TestClient) -> None:
    rows = policy_file(rows=2)  # meta is free JSON: anything can be in its free fields
    with np.load(io.BytesIO(rows), allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    arrays["meta"] = np.array('{"world": [1, 2], "episodes": 1e400, "variant": "eq1"}')
    answer = client.put("/api/policies/odd", content=npz(**arrays))
    assert answer.status_code == 201, answer.text
    info = answer.json()
    assert info["world"] is None and info["episodes"] is None
    # the fields the loaders act on are checked (rlpr.policy.check_meta)
    for field, value in (("grlpr", '"yes"'), ("num_actions", "true"), ("num_rays", "1e9")):
        arrays["meta"] = np.array(f'{{"variant": "eq1", "{field}": {value}}}')
        refused = client.put("/api/policies/odd2", content=npz(**arrays))
        assert refused.status_code == 422, refused.text
        assert f"meta.{field}: expected" in refused.json()["detail"]
