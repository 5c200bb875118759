"""``rlpr-lab world ...`` run in-process: exit codes, one line per problem, no tracebacks."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.cli import main
from sim.loading import list_worlds

OFFICE = Path(__file__).resolve().parents[3] / "worlds" / "office.json"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_validate_shipped_worlds(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "world", "validate", "office", str(OFFICE))
    assert code == 0, err
    lines = out.splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("office: ok: office, 28 walls, 28 landmarks, goal 2.80 m²")
    assert "goal reachable from 100% of the start area" in lines[0]
    assert err == ""


def test_every_file_of_the_worlds_folder_is_a_valid_world(
        capsys: pytest.CaptureFixture[str]) -> None:
    # `rlpr-lab world validate worlds/*.json`, as a shell expands it: nothing but worlds there
    files = sorted(str(path) for path in OFFICE.parent.glob("*.json"))
    assert len(files) == len(list_worlds()) >= 8
    code, out, err = run(capsys, "world", "validate", *files)
    assert code == 0, err
    assert len(out.splitlines()) == len(files) and err == ""


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (b"", "bad.json: file: expected a JSON world document, found an empty file"),
        (b"\xff\xfe{", "bad.json: byte 0: expected UTF-8 text, found byte 0xff"),
        (b"[" * 50_000, "bad.json: file: expected JSON nested at most 32 levels deep"),
        (b"{oops", "bad.json: line 1 column 2: expected valid JSON"),
    ],
)
def test_validate_bad_documents(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, content: bytes, expected: str
) -> None:
    path = tmp_path / "bad.json"
    path.write_bytes(content)
    code, out, err = run(capsys, "world", "validate", str(path))
    assert code == 2
    assert out == ""
    assert err.splitlines()[0].startswith(f"{path}: {expected.split(': ', 1)[1]}"), err
    assert "Traceback" not in err


def test_validate_reports_every_problem_one_per_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    world = json.loads(OFFICE.read_text())
    world["walls"][3]["end"] = ["XXX", 1.0]
    world["colour"] = "blue"
    path = tmp_path / "two.json"
    path.write_text(json.dumps(world).replace('"XXX"', "NaN"))
    code, _, err = run(capsys, "world", "validate", str(path))
    assert code == 2
    assert err.splitlines() == [f"{path}: walls[3].end[0]: expected a finite number, found NaN"]
    path.write_text(json.dumps(world))
    code, _, err = run(capsys, "world", "validate", str(path), "office")
    assert code == 2
    assert err.splitlines() == [
        f"{path}: walls[3].end[0]: expected a number, found the string 'XXX'",
        f"{path}: colour: expected no such field (unknown fields are not allowed), "
        "found unknown field 'colour'",
    ]


def test_validate_geometry_problem(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    world = json.loads(OFFICE.read_text())
    world["walls"].append({"start": [6.0, 8.3], "end": [8.0, 8.3], "landmark": 500})
    path = tmp_path / "sealed.json"
    path.write_text(json.dumps(world))
    code, _, err = run(capsys, "world", "validate", str(path))
    assert code == 2
    assert (
        f"{path}: start_regions[0]: expected a region from which the robot can reach the goal"
        in err
    )


def test_validate_missing_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = run(capsys, "world", "validate", str(tmp_path / "nope.json"), str(tmp_path))
    assert code == 2
    lines = err.splitlines()
    assert lines[0].endswith(
        "file: expected an existing world file or a shipped world "
        f"({', '.join(list_worlds())}), found no such file"
    )
    assert lines[1] == f"{tmp_path}: file: expected a world file, found a directory"


def test_list(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "world", "list")
    assert code == 0
    names = [line.split()[0] for line in out.splitlines()]
    assert names == list_worlds()
    assert set(names) >= {"office", "office-scaled", "office-angled", "office-nolandmarks", "floor"}
    assert all(len(line.split(maxsplit=1)) == 2 for line in out.splitlines())


def test_a_user_file_named_like_a_shipped_world_is_named_not_silently_hidden(
        capsys: pytest.CaptureFixture[str], tmp_path: Path,
        caplog: pytest.LogCaptureFixture) -> None:
    from app.web import WebSettings, create_app

    worlds = tmp_path / "data" / "worlds"
    worlds.mkdir(parents=True)
    (worlds / "office.json").write_text("{}")
    shipped = Path(__file__).resolve().parents[3] / "worlds" / "floor.json"
    (worlds / "mine.json").write_text(shipped.read_text())
    code, out, err = run(capsys, "world", "list", "--data-dir", str(tmp_path / "data"))
    assert code == 0
    assert [line.split()[0] for line in out.splitlines()] == [*list_worlds(), "mine"]
    assert err == (f"rlpr-lab: note: {worlds / 'office.json'} is not offered: 'office' is a "
                   "shipped world's name; rename the file to use it\n")
    create_app(WebSettings(data_dir=tmp_path / "data"))
    assert "office.json is not offered" in caplog.text


@pytest.mark.parametrize("suffix", [".png", ".svg"])
def test_render(capsys: pytest.CaptureFixture[str], tmp_path: Path, suffix: str) -> None:
    out_path = tmp_path / "sub" / f"office{suffix}"
    code, out, err = run(capsys, "world", "render", "office", "--out", str(out_path))
    assert code == 0, err
    assert out.strip() == f"wrote {out_path}"
    data = out_path.read_bytes()
    assert data.startswith(b"\x89PNG") if suffix == ".png" else b"<svg" in data[:500]
    assert [p.name for p in out_path.parent.iterdir()] == [out_path.name]  # no temp file left


def test_render_errors(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = run(capsys, "world", "render", "office", "--out", str(tmp_path / "x.jpg"))
    assert code == 2
    assert err.startswith("rlpr-lab: error: --out: expected a file ending in .png or .svg")
    bad = tmp_path / "bad.json"
    bad.write_bytes(b"{}")
    code, _, err = run(capsys, "world", "render", str(bad), "--out", str(tmp_path / "x.png"))
    assert code == 2
    assert err.startswith(f"rlpr-lab: error: {bad}: schema_version: expected this field")
    assert len(err.splitlines()) == 1
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, _, err = run(capsys, "world", "render", "office", "--out", str(blocker / "x.png"))
    assert code == 2 and err.startswith("rlpr-lab: error:") and "Traceback" not in err


@pytest.mark.parametrize(
    "argv",
    [
        ["world", "--help"],
        ["world", "validate", "--help"],
        ["world", "list", "--help"],
        ["world", "render", "--help"],
    ],
)
def test_help(capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    with pytest.raises(SystemExit) as exited:
        main(argv)
    assert exited.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: rlpr-lab world")
    assert len(out.splitlines()) > 4


def test_usage_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["world"]) == 2
    with pytest.raises(SystemExit) as exited:
        main(["world", "validate"])
    assert exited.value.code == 2
    assert "the following arguments are required: FILE" in capsys.readouterr().err
