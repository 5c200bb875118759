"""The world model and the loader: every kind of bad input becomes a WorldError naming where."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim.loading import MAX_FILE_BYTES, WorldError, load_world, parse_world
from sim.world import SCHEMA_PATH, Pose, Wall, World, world_schema_text

OFFICE_TEXT = (Path(__file__).resolve().parents[2] / "worlds" / "office.json").read_bytes()


def office() -> dict[str, Any]:
    return json.loads(OFFICE_TEXT)


def problems_of(data: bytes) -> list[str]:
    with pytest.raises(WorldError) as caught:
        parse_world(data, "test.json")
    assert caught.value.problems, "a WorldError must list its problems"
    return [str(p) for p in caught.value.problems]


def dumped(world: dict[str, Any]) -> bytes:
    return json.dumps(world).encode()


def test_office_parses_and_round_trips() -> None:
    world = parse_world(OFFICE_TEXT, "office.json")
    assert world.name == "office"
    again = parse_world(world.model_dump_json().encode(), "again.json")
    assert again == world


def test_python_construction_is_strict() -> None:
    wall = Wall(start=(0.0, 0.0), end=(1, 0), landmark=3)
    assert wall.end == (1.0, 0.0)
    with pytest.raises(ValueError):
        Wall.model_validate({"start": ("0", 0.0), "end": (1.0, 0.0)})
    with pytest.raises(ValueError):
        Pose(x=0.0, y=0.0, theta=math.nan)


def set_path(tree: Any, path: tuple[Any, ...], value: Any) -> Any:
    tree = copy.deepcopy(tree)
    node = tree
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return tree


@pytest.mark.parametrize(
    ("path", "value", "location", "expected"),
    [
        (("schema_version",), 2, "schema_version", "1 (the only schema_version)"),
        (("schema_version",), "1", "schema_version", "1 (the only"),
        (("name",), "Office!", "name", "lower-case letters a-z, digits"),
        (("name",), "", "name", "lower-case letters a-z, digits"),
        (("description",), "x" * 2001, "description", "at most 2000"),
        (("landmarks",), "yes", "landmarks", "true or false"),
        (("landmarks",), 1, "landmarks", "true or false"),
        (("bounds", "xmax"), -5.0, "bounds.xmax", "xmax > xmin"),
        (("bounds", "ymin"), "0", "bounds.ymin", "a number"),
        (("bounds", "xmin"), True, "bounds.xmin", "a number"),
        (("walls",), [], "walls", "at least 1"),
        (("walls", 3, "end"), [1.0], "walls[3].end[1]", "this field"),
        (("walls", 3, "end"), [1.0, 2.0, 3.0], "walls[3].end", "at most 2"),
        (("walls", 3, "end", 0), 1000.5, "walls[3].end[0]", "less than or equal to 1000"),
        (("walls", 3, "start", 1), -1e6, "walls[3].start[1]", "greater than or equal to -1000"),
        (("walls", 3, "landmark"), 1.5, "walls[3].landmark", "an integer"),
        (("walls", 3, "landmark"), -1, "walls[3].landmark", "greater than or equal to 0"),
        (("walls", 3, "landmark"), None, "walls[3].landmark", "a landmark id >= 0"),
        (("walls", 3, "landmark"), 0, "walls[3].landmark", "an id no other wall has"),
        (("walls", 3, "colour"), "red", "walls[3].colour", "no such field"),
        (("goal",), [[0.0, 0.0], [1.0, 1.0]], "goal", "at least 3"),
        (("goal", 1), "x", "goal[1]", "a list [x, y]"),
        (("start_regions",), [], "start_regions", "at least 1"),
        (("test_starts", 2, "theta"), 7.0, "test_starts[2].theta", "less than or equal to"),
        (("test_starts", 2, "z"), 0.0, "test_starts[2].z", "no such field"),
        (("extra",), {"a": 1}, "extra", "no such field"),
    ],
)
def test_model_rejects(path: tuple[Any, ...], value: Any, location: str, expected: str) -> None:
    lines = problems_of(dumped(set_path(office(), path, value)))
    assert any(line.startswith(f"{location}: expected") and expected in line for line in lines), (
        lines
    )


def test_missing_field_is_named() -> None:
    world = office()
    del world["goal"]
    assert problems_of(dumped(world)) == [
        "goal: expected this field (it is required), found nothing"
    ]


def test_landmark_given_when_world_has_none() -> None:
    world = office()
    world["landmarks"] = False
    lines = problems_of(dumped(world))
    assert lines[0].startswith("walls[0].landmark: expected null (the world declares landmarks")


def test_too_many_walls() -> None:
    world = office()
    world["walls"] = world["walls"] * 200
    assert any(line.startswith("walls: expected") for line in problems_of(dumped(world)))


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_numbers_are_located(literal: str) -> None:
    text = OFFICE_TEXT.decode()
    marker = '"end": [\n        2.0,'
    assert marker in text
    broken = text.replace(marker, f'"end": [\n        {literal},', 1)
    lines = problems_of(broken.encode())
    assert len(lines) == 1
    assert lines[0].startswith("walls[")
    assert ".end[0]: expected a finite number, found" in lines[0]
    if literal != "1e999":
        assert lines[0].endswith(f"found {literal}")


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        (b"", "found an empty file"),
        (b"   \n\t ", "found an empty file"),
        (b"{", "line 1 column 2: expected valid JSON"),
        (b"[1, 2]", "expected an object"),
        (b"null", "expected an object"),
        (b'"office"', "expected an object"),
        (b"\x89PNG\r\n\x1a\n\x00\x00", "byte 0: expected UTF-8 text, found byte 0x89"),
        ('{"name": "bür"}'.encode("latin-1"), "expected UTF-8 text, found byte 0xfc"),
        (b"[" * 100_000 + b"]" * 100_000, "expected JSON nested at most"),
        (b'{"a":' * 40 + b"1" + b"}" * 40, "expected JSON nested at most"),
        (b'{"name": "a", "name": "b"}', "key 'name' twice"),
        (b"1" * 5000, "numbers of ordinary size"),
        (b"\x00\x01\x02", "expected valid JSON"),
    ],
)
def test_bad_documents(data: bytes, fragment: str) -> None:
    lines = problems_of(data)
    assert any(fragment in line for line in lines), lines


def test_utf8_bom_is_accepted() -> None:
    assert parse_world(b"\xef\xbb\xbf" + OFFICE_TEXT, "bom.json").name == "office"


def test_a_file_checked_before_is_parsed_again_and_a_changed_one_checked_again(
        tmp_path: Path) -> None:
    # a valid file's bytes are remembered once checked: loading them again gives an equal,
    # separate world (no list shared with another caller) without checking the geometry again
    first, second = parse_world(OFFICE_TEXT, "a.json"), parse_world(OFFICE_TEXT, "b.json")
    assert first == second and first is not second
    second.start_regions[0].append((0.0, 0.0))
    assert parse_world(OFFICE_TEXT, "c.json") == first
    # one wall moved onto another: the new bytes are checked, and refused, every time
    broken = office()
    broken["walls"][1] = copy.deepcopy(broken["walls"][0])
    path = tmp_path / "office.json"
    path.write_bytes(dumped(broken))
    for _ in range(2):
        with pytest.raises(WorldError, match="walls"):
            load_world(path)
    path.write_bytes(OFFICE_TEXT)
    assert load_world(path) == first


def test_huge_data_is_refused_before_parsing() -> None:
    lines = problems_of(b" " * (MAX_FILE_BYTES + 1))
    assert lines == [
        f"file: expected at most {MAX_FILE_BYTES} bytes, found {MAX_FILE_BYTES + 1} bytes"
    ]


def test_huge_file_is_refused_by_its_size(tmp_path: Path) -> None:
    path = tmp_path / "huge.json"
    with path.open("wb") as file:
        file.truncate(MAX_FILE_BYTES + 10)  # sparse: no 5 MiB written
    with pytest.raises(WorldError) as caught:
        load_world(path)
    assert "found 5242890 bytes" in str(caught.value)


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(WorldError, match="found no such file"):
        load_world(tmp_path / "nope.json")
    with pytest.raises(WorldError, match="found a directory"):
        load_world(tmp_path)
    with pytest.raises(WorldError, match="shipped world"):
        load_world("no-such-world")
    with pytest.raises(WorldError) as caught:
        load_world("ofice")  # a typo of a shipped world's name
    assert str(caught.value).endswith("found no such file (did you mean 'office'?)")
    with pytest.raises(WorldError) as caught:
        load_world("qqqq")
    assert str(caught.value).endswith("found no such file")


def test_error_message_is_one_line_naming_the_file() -> None:
    world = set_path(office(), ("walls", 3, "end", 0), "x")
    world = set_path(world, ("walls", 4, "end", 0), "y")
    with pytest.raises(WorldError) as caught:
        parse_world(dumped(world), "office.json")
    message = str(caught.value)
    assert "\n" not in message
    assert message == (
        "office.json: walls[3].end[0]: expected a number, found the string 'x' "
        "(and 1 more problem)"
    )
    assert caught.value.lines()[1].startswith("office.json: walls[4].end[0]")
    assert isinstance(caught.value, ValueError)


def test_schema_file_is_current() -> None:
    assert SCHEMA_PATH.read_text(encoding="utf-8") == world_schema_text(), (
        "sim/world.schema.json is stale: run python -m sim.world"
    )


def test_schema_documents_units() -> None:
    schema = json.loads(world_schema_text())
    for definition in [schema, *schema["$defs"].values()]:
        for name, field in definition.get("properties", {}).items():
            assert field.get("description"), f"{definition['title']}.{name} has no description"
    assert "radians" in schema["$defs"]["Pose"]["properties"]["theta"]["description"]
    assert "m" in schema["$defs"]["Bounds"]["properties"]["xmin"]["description"]
    assert schema["additionalProperties"] is False


# --- fuzzing: only a World or a WorldError, whatever the input ------------------------------


def parses_or_world_error(data: bytes) -> None:
    try:
        world = parse_world(data, "fuzz.json")
    except WorldError as error:
        assert error.problems
        assert all(isinstance(str(p), str) and "\n" not in str(p) for p in error.problems)
    else:
        assert isinstance(world, World)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_fuzz_random_bytes(data: bytes) -> None:
    parses_or_world_error(data)


@settings(max_examples=200, deadline=None)
@given(json_values)
def test_fuzz_random_json(value: Any) -> None:
    parses_or_world_error(json.dumps(value).encode())


def _paths(tree: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    found = [prefix] if prefix else []
    if isinstance(tree, dict):
        for key, value in tree.items():
            found += _paths(value, (*prefix, key))
    elif isinstance(tree, list):
        for index, value in enumerate(tree[:3]):
            found += _paths(value, (*prefix, index))
    return found


OFFICE_PATHS = _paths(office())


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(OFFICE_PATHS), json_values), min_size=1, max_size=3))
def test_fuzz_mutated_office(mutations: list[tuple[tuple[Any, ...], Any]]) -> None:
    world = office()
    for path, value in mutations:
        try:
            world = set_path(world, path, value)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed the parent
    parses_or_world_error(json.dumps(world).encode())


@settings(max_examples=150, deadline=None)
@given(st.integers(0, len(OFFICE_TEXT) - 1), st.binary(min_size=1, max_size=4))
def test_fuzz_corrupted_office_bytes(position: int, junk: bytes) -> None:
    parses_or_world_error(OFFICE_TEXT[:position] + junk + OFFICE_TEXT[position + len(junk) :])
