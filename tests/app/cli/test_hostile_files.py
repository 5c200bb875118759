"""Hand-made and hostile files given to the CLI (findings of a review): each is one line
naming what is wrong, exit 2, never a traceback, a machine-sized allocation, or a policy
lost to a command that writes."""

from __future__ import annotations

import hashlib
import io
import zipfile
from pathlib import Path

import numpy as np
import pytest

from app.cli import main

DEMO = Path(__file__).resolve().parents[3] / "demos" / "office-grlpr.npz"


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _npy(header_shape: tuple[int, ...], data: bytes, descr: str = "<f8") -> bytes:
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buffer, {"descr": descr, "fortran_order": False, "shape": header_shape})
    return buffer.getvalue() + data


def _with_member(tmp_path: Path, name: str, content: bytes, source: Path = DEMO) -> Path:
    """``source`` with its member ``name`` replaced by ``content``."""
    path = tmp_path / f"{name.removesuffix('.npy')}-edited.npz"
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(path, "w") as new:
        for member in old.infolist():
            new.writestr(member.filename,
                         content if member.filename == name else old.read(member.filename))
    return path


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rlpr-lab: error: "), err[-2000:]
    return lines[0]


def test_a_header_claiming_a_huge_array_is_refused_before_numpy_allocates_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bomb = _with_member(tmp_path, "q.npy", _npy((10**11, 3), b"\0" * 24))
    assert bomb.stat().st_size < 2_000_000
    for argv in (["evaluate", "--policy", str(bomb), "--runs", "1"],
                 ["transfer", "--policy", str(bomb), "--out", str(tmp_path / "t")]):
        code, _, err = run_cli(capsys, *argv)
        line = _one_error_line(err)
        assert code == 2 and "array 'q'" in line and "header claims shape" in line, line


def test_an_object_array_is_named_as_pickled_data_and_never_loaded(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    edited = _with_member(tmp_path, "meta.npy", _npy((1,), b"\x80\x04N.", descr="|O"))
    code, _, err = run_cli(capsys, "evaluate", "--policy", str(edited), "--runs", "1")
    line = _one_error_line(err)
    assert code == 2 and "array 'meta'" in line and "never loads" in line, line


def test_a_meta_nested_past_any_sense_is_one_line_not_a_recursion_error(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = "[" * 100_000 + "]" * 100_000
    deep = np.array(text)
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, deep)
    edited = _with_member(tmp_path, "meta.npy", buffer.getvalue())
    code, _, err = run_cli(capsys, "evaluate", "--policy", str(edited), "--runs", "1")
    line = _one_error_line(err)
    assert code == 2 and "meta: expected JSON nested at most" in line, line


def test_a_file_that_is_not_an_archive_is_never_offered_to_pickle(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = tmp_path / "notes.npz"
    text.write_text("hello, this is not a policy\n")
    code, _, err = run_cli(capsys, "train", "--episodes", "20", "--out", str(tmp_path / "run"),
                           "--init-from", str(text), "--quiet")
    line = _one_error_line(err)
    assert code == 2 and "--init-from" in line and "zip archive" in line, line
    assert "pickle" not in line and "allow_pickle" not in line
    code, _, err = run_cli(capsys, "train", "--episodes", "20", "--out", str(tmp_path / "run2"),
                           "--init-from", str(DEMO), "--quiet")
    line = _one_error_line(err)
    assert code == 2 and "'rlpr-lab transfer' writes one" in line, line


def test_transfer_never_replaces_the_policy_it_transfers_and_keeps_others_without_force(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "keep"
    folder.mkdir()
    source = folder / "policy.npz"
    source.write_bytes(DEMO.read_bytes())
    digest = hashlib.sha256(source.read_bytes()).hexdigest()
    for extra in ([], ["--force"]):
        code, _, err = run_cli(capsys, "transfer", "--policy", str(source), "--out",
                               str(folder), *extra)
        line = _one_error_line(err)
        assert code == 2 and "is the policy being transferred" in line, line
    assert hashlib.sha256(source.read_bytes()).hexdigest() == digest

    out = tmp_path / "t"
    assert run_cli(capsys, "transfer", "--policy", str(source), "--out", str(out))[0] == 0
    first = (out / "policy.npz").read_bytes()
    code, _, err = run_cli(capsys, "transfer", "--policy", str(source), "--out", str(out),
                           "--method", "weighted")
    assert code == 2 and "exists already; --force replaces it" in _one_error_line(err)
    assert (out / "policy.npz").read_bytes() == first
    code, _, _ = run_cli(capsys, "transfer", "--policy", str(source), "--out", str(out),
                         "--method", "weighted", "--force")
    assert code == 0 and (out / "policy.npz").read_bytes() != first


def test_a_lesson_nested_thousands_deep_or_endless_is_one_problem(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    code, out, err = run_cli(capsys, "lesson", "check", str(deep))
    assert code == 2 and "nested too deep" in out + err, (out, err)
    code, out, err = run_cli(capsys, "lesson", "check", "/dev/zero")  # would read forever
    assert code == 2 and "larger than 256 KiB" in out + err, (out, err)
    data = tmp_path / "data"
    (data / "lessons").mkdir(parents=True)
    (data / "lessons" / "deep.toml").write_text(deep.read_text())
    code, out, err = run_cli(capsys, "lesson", "list", "--data-dir", str(data))
    assert code == 0 and "not loaded:" in out + err and "nested too deep" in out + err


def test_a_full_disk_and_an_out_folder_that_cannot_be_made_are_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    class Full(io.StringIO):
        def flush(self) -> None:
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(sys, "stdout", Full())
    code = main(["readings"])
    monkeypatch.undo()
    _, err = capsys.readouterr()
    assert code == 2 and _one_error_line(err).endswith("No space left on device"), err
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    code, _, err = run_cli(capsys, "reproduce", "eq5-office", "--quick", "--seeds", "1",
                           "--workers", "1", "--out", str(blocker / "sub"))
    assert code == 2 and "--out: cannot make the folder" in _one_error_line(err)


def _with_meta(tmp_path: Path, **changes: object) -> Path:
    import json

    with zipfile.ZipFile(DEMO) as archive, archive.open("meta.npy") as stream:
        meta = json.loads(str(np.lib.format.read_array(stream)))
    meta.update(changes)
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, np.array(json.dumps(meta)))
    return _with_member(tmp_path, "meta.npy", buffer.getvalue())


@pytest.mark.parametrize(("changes", "message"), [
    ({"reading": "bogus"}, "meta.reading: expected null or one of"),
    ({"num_actions": 5}, "meta.num_actions is 5, but the table has 3 (q columns)"),
    ({"num_rays": 3}, "meta.num_rays is 3, but the table has 7 (obs_landmarks columns)"),
    ({"grlpr": False}, "meta.grlpr is false, but the coarse tiling holds learned values"),
])
def test_a_meta_that_contradicts_its_table_or_names_no_reading_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], changes: dict[str, object],
        message: str) -> None:
    """Each was taken as it was: evaluate ran under another reading, transfer copied it."""
    edited = _with_meta(tmp_path, **changes)
    for argv in (["evaluate", "--policy", str(edited), "--runs", "1"],
                 ["transfer", "--policy", str(edited), "--out", str(tmp_path / "t")]):
        code, _, err = run_cli(capsys, *argv)
        assert code == 2 and message in _one_error_line(err), err


def test_train_refuses_a_result_file_that_is_a_folder_before_it_trains(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Found only after training, the run's first files were left without summary.json, and
    the next try said the folder held a run already."""
    out = tmp_path / "run"
    (out / "curves.png").mkdir(parents=True)
    code, _, err = run_cli(capsys, "train", "--episodes", "20", "--quiet", "--out", str(out))
    assert code == 2 and "curves.png is a folder" in _one_error_line(err)
    assert sorted(p.name for p in out.iterdir()) == ["curves.png"]


def test_demo_build_refuses_an_output_it_cannot_write_before_it_trains(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Found only after minutes of training, the policies were built and then lost."""
    out = tmp_path / "demos"
    (out / "manifest.json").mkdir(parents=True)
    code, _, err = run_cli(capsys, "demo", "build", "--only", "office-grlpr", "--out", str(out))
    assert code == 2 and "manifest.json is a folder" in _one_error_line(err)
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json"]  # nothing trained
    under_a_file = tmp_path / "a-file"
    under_a_file.write_text("x")
    code, _, err = run_cli(capsys, "demo", "build", "--only", "office-grlpr",
                           "--out", str(under_a_file / "demos"))
    assert code == 2 and "cannot make the folder" in _one_error_line(err)


@pytest.mark.parametrize("argv", [
    ["train", "--episodes", "5", "--out", ""],
    ["reproduce", "--out", ""],
    ["evaluate", "--policy", ""],
    ["world", "list", "--data-dir", ""],
])
def test_an_empty_path_is_refused_not_taken_as_the_current_folder(
        argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    """``--out "$UNSET"`` used to write a run into the current folder."""
    with pytest.raises(SystemExit) as exited:
        main(argv)
    _, err = capsys.readouterr()
    assert exited.value.code == 2 and "expected a path, got an empty string" in err


def test_a_data_folder_that_is_a_file_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a_file = tmp_path / "data"
    a_file.write_text("not a folder")
    for argv in (["world", "list", "--data-dir", str(a_file)],
                 ["train", "--episodes", "5", "--out", str(tmp_path / "r"),
                  "--data-dir", str(a_file)]):
        with pytest.raises(SystemExit) as exited:
            main(argv)
        _, err = capsys.readouterr()
        assert exited.value.code == 2 and f"{a_file} is a file, not a folder" in err
    assert a_file.read_text() == "not a folder"


def test_control_characters_in_a_path_or_a_message_never_reach_the_terminal_raw(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A name holding an escape sequence cleared the terminal when it was echoed."""
    with pytest.raises(SystemExit) as exited:
        main(["evaluate", "--policy", str(tmp_path / "x\x1b[2J\nfake line.npz")])
    _, err = capsys.readouterr()
    assert exited.value.code == 2 and "\x1b" not in err
    assert "the path holds the control character \\x1b" in err
    # a name the command finds by itself (not an argument) is escaped where it is printed
    name = tmp_path / "y\u202egpj.npz"
    code, _, err = run_cli(capsys, "evaluate", "--policy", str(name), "--runs", "1")
    line = _one_error_line(err)
    assert code == 2 and "\u202e" not in err and "y\\u202egpj.npz: no such policy file" in line
