"""Helpers for the API and storage tests: an app on a temporary data folder (no lifespan, so
no viser), and small valid worlds and policy files built in memory."""

from __future__ import annotations

import io
import json
import tempfile
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from fastapi.testclient import TestClient

from app.web import WebSettings, create_app
from rlpr.policy import policy_bytes, save_transferred
from rlpr.qtable import table_from_rows
from rlpr.regions import num_bits
from rlpr.transfer import TransferredPolicy

REPO = Path(__file__).resolve().parents[2]
NUM_RAYS = 7


def make_client(data_dir: Path, **settings: Any) -> TestClient:
    """A client of the app; ``with`` is not used, so the lifespan (viser) never starts: the
    worlds, policies and runs routes do not need it."""
    app = create_app(WebSettings(port=0, max_jobs=1, data_dir=data_dir, **settings))
    client = TestClient(app, raise_server_exceptions=False)
    client.event_hooks = {"request": [_upload_type]}
    return client


def _upload_type(request: httpx.Request) -> None:
    """Give a raw upload without a Content-Type the one its route needs, as a real client
    sends it (``curl -H 'Content-Type: ...'``); tests of that check set one explicitly."""
    if request.method in ("POST", "PUT") and "content-type" not in request.headers:
        if request.url.path.startswith("/api/policies/"):
            request.headers["Content-Type"] = "application/octet-stream"
        elif request.url.path.startswith("/api/worlds"):
            request.headers["Content-Type"] = "application/json"


def world_json(name: str = "mine", base: str = "office") -> dict[str, Any]:
    data: dict[str, Any] = json.loads((REPO / "worlds" / f"{base}.json").read_text())
    data["name"] = name
    return data


def policy_file(rows: int = 3, seed: int = 0, world: str = "office") -> bytes:
    """A valid tabular policy.npz with ``rows`` observations (random Q-values)."""
    rng = np.random.default_rng(seed)
    codes = rng.integers(0, 1 << num_bits("eq1"), rows).astype(np.int32)
    keys = np.concatenate(
        [rng.integers(-1, 20, (rows, NUM_RAYS)).astype(np.int32), codes[:, None]], axis=1)
    table = table_from_rows(keys, rng.normal(size=(rows, 3)),
                            np.zeros((1 << num_bits("eq1"), 3)))
    meta = {"world": world, "variant": "eq1", "grlpr": False, "num_actions": 3,
            "episodes": 100}
    return policy_bytes(table, meta)


def transferred_file() -> bytes:
    """A valid rlpr-only policy file (rlpr-lab transfer)."""
    codes = 1 << num_bits("eq1")
    q = np.zeros((codes, 3))
    q[5] = [0.1, -0.2, 0.3]
    support = np.zeros(codes, dtype=np.int64)
    support[5] = 2
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "t.npz"
        save_transferred(path, TransferredPolicy(q, support, q != 0),
                         {"source": "test", "num_actions": 3})
        return path.read_bytes()


def npz(**arrays: Any) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()
