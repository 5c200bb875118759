"""The CLI sees a world saved through the API: world list/validate and train --data-dir;
a run trained into DATA_DIR/runs shows up under /api/runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.cli import main
from tests.support.api import make_client, world_json


@pytest.mark.slow
def test_a_world_saved_through_the_api_is_listed_validated_and_trained_on(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))  # keep the real folder out
    data = tmp_path / "data"
    client = make_client(data)
    body = world_json("classroom-1")
    body["description"] = "Made in the browser. Second sentence."
    assert client.post("/api/worlds", json=body).status_code == 201

    assert main(["world", "list", "--data-dir", str(data)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1].split() == ["classroom-1", "(user)", "Made", "in", "the", "browser"]
    assert main(["world", "list"]) == 0  # the default data folder has no user worlds
    assert "classroom-1" not in capsys.readouterr().out

    assert main(["world", "validate", "classroom-1", "--data-dir", str(data)]) == 0
    assert capsys.readouterr().out.startswith("classroom-1: ok: classroom-1, ")
    assert main(["world", "validate", "classroom-1"]) == 2
    capsys.readouterr()

    out = data / "runs" / "first"
    argv = ["train", "--world", "classroom-1", "--data-dir", str(data), "--episodes", "100",
            "--out", str(out), "--quiet", "--json"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert summary["episodes"] == 100
    assert json.loads((out / "config.json").read_text())["world"] == "classroom-1"

    (run,) = client.get("/api/runs").json()
    assert (run["name"], run["world"], run["episodes"], run["has_policy"]) == (
        "first", "classroom-1", 100, True)
    detail = client.get("/api/runs/first").json()
    assert [row["episode"] for row in detail["curves"]] == [100]


def test_the_default_data_folder_is_used_without_data_dir(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    client = make_client(tmp_path / "rlpr-lab")  # what platformdirs gives under XDG_DATA_HOME
    assert client.post("/api/worlds", json=world_json("at-home")).status_code == 201
    assert main(["world", "list"]) == 0
    assert "at-home" in capsys.readouterr().out
