"""/api/runs: training runs of the data folder with their summary and curves as JSON rows."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from rlpr.runs import CURVE_FIELDS
from tests.support.api import make_client

ROWS = [
    {"episode": 100, "success_rate": 0.25, "collision_rate": 0.5, "timeout_rate": 0.25,
     "mean_steps": 80.0, "train_success_rate": 0.1, "observations": 120, "seconds": 1.5},
    {"episode": 200, "success_rate": 0.5, "collision_rate": 0.25, "timeout_rate": 0.25,
     "mean_steps": 70.0, "train_success_rate": 0.3, "observations": 180, "seconds": 3.0},
]


def _run(folder: Path, rows: list[dict[str, float]] = ROWS, summary: object = None) -> None:
    folder.mkdir(parents=True)
    (folder / "config.json").write_text(json.dumps({"world": "office", "train": {"seed": 3}}))
    lines = [",".join(CURVE_FIELDS)] + [",".join(str(r[k]) for k in CURVE_FIELDS) for r in rows]
    (folder / "curves.csv").write_text("\n".join(lines) + "\n")
    if summary is not None:
        (folder / "summary.json").write_text(json.dumps(summary))


@pytest.fixture
def client(tmp_path: Path) -> TestClient:
    return make_client(tmp_path)


def test_runs_are_listed_with_their_summary(client: TestClient, tmp_path: Path) -> None:
    assert client.get("/api/runs").json() == []
    _run(tmp_path / "runs" / "b-run", summary={"episodes": 200, "final_success_rate": 0.4})
    _run(tmp_path / "runs" / "a-run")
    (tmp_path / "runs" / "Not.A.Name").mkdir()
    listed = client.get("/api/runs").json()
    assert [r["name"] for r in listed] == ["a-run", "b-run"]
    assert listed[0]["episodes"] is None and listed[0]["world"] == "office"
    assert listed[1]["episodes"] == 200 and listed[1]["final_success_rate"] == 0.4
    assert listed[1]["has_policy"] is False


def test_one_run_has_its_curves_as_rows(client: TestClient, tmp_path: Path) -> None:
    _run(tmp_path / "runs" / "r1")
    detail = client.get("/api/runs/r1").json()
    assert detail["curves"] == ROWS
    assert detail["config"] == {"world": "office", "train": {"seed": 3}}
    assert detail["problems"] == []
    assert client.get("/api/runs/r2").status_code == 404


def test_damaged_run_files_are_problems_not_errors(client: TestClient, tmp_path: Path) -> None:
    folder = tmp_path / "runs" / "broken"
    _run(folder, summary={"episodes": "many", "seconds": float("nan"), "steps": True})
    (folder / "curves.csv").write_text("episode,success_rate\nx,y\n")
    (folder / "config.json").write_text('{"world": NaN}')
    listed = client.get("/api/runs").json()
    assert listed[0]["episodes"] is None and listed[0]["seconds"] is None
    detail = client.get("/api/runs/broken")
    assert detail.status_code == 200
    assert detail.json()["curves"] == []
    assert "curves.csv" in detail.json()["problems"][0]

    nan_rows = [dict(ROWS[0], success_rate=float("nan")), ROWS[1]]
    _run(tmp_path / "runs" / "nan", rows=nan_rows)
    detail = client.get("/api/runs/nan").json()
    assert detail["curves"] == [ROWS[1]]
    assert "non-finite" in detail["problems"][0]


def test_a_huge_episode_or_a_config_nested_past_the_parser_is_a_problem(
        client: TestClient, tmp_path: Path) -> None:
    """An episode of 1e400 (inf as an int) and a config.json nested 100,000 deep answered 500."""
    _run(tmp_path / "runs" / "huge", rows=[dict(ROWS[0], episode="1e400")])  # type: ignore[dict-item]
    detail = client.get("/api/runs/huge")
    assert detail.status_code == 200, detail.text
    assert "curves.csv does not read" in detail.json()["problems"][0]
    _run(tmp_path / "runs" / "deep")
    (tmp_path / "runs" / "deep" / "config.json").write_text("[" * 100_000 + "]" * 100_000)
    assert client.get("/api/runs").status_code == 200
    deep = client.get("/api/runs/deep")
    assert deep.status_code == 200 and deep.json()["config"] == {}
