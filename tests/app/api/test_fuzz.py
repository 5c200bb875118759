"""Property-based fuzzing of the worlds, policies and runs routes from /openapi.json
(schemathesis: valid and invalid requests generated from the schema): no answer is a 5xx and
no request reaches the last-resort error handler."""

from __future__ import annotations

import atexit
import logging
import shutil
import tempfile
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

from tests.support.api import make_client, policy_file, world_json

DATA_DIR = Path(tempfile.mkdtemp(prefix="rlpr-fuzz-"))  # made at import: schema needs it
atexit.register(shutil.rmtree, DATA_DIR, ignore_errors=True)
_client = make_client(DATA_DIR)
# something to find: a user world, a policy and a run
assert _client.post("/api/worlds", json=world_json("mine")).status_code == 201
assert _client.put("/api/policies/p1", content=policy_file()).status_code == 201
(DATA_DIR / "runs" / "r1").mkdir(parents=True)
(DATA_DIR / "runs" / "r1" / "config.json").write_text('{"world": "office"}')

schema = schemathesis.openapi.from_asgi("/openapi.json", _client.app).include(
    path_regex=r"^/api/(worlds|policies|runs)")


@pytest.fixture
def no_last_resort(caplog: pytest.LogCaptureFixture):
    with caplog.at_level(logging.ERROR, logger="app.api"):
        yield
    reached = [r for r in caplog.records if r.name == "app.api"]
    assert not reached, reached[0].getMessage()


@schema.parametrize()
@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_request_gets_a_5xx(case: schemathesis.Case, no_last_resort: None) -> None:
    response = case.call()
    assert response.status_code < 500, (case.method, case.formatted_path, response.text[:300])
    if response.status_code >= 400:
        assert response.json()["detail"], "every error names its problem"
