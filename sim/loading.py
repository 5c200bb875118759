"""Reading world files: bytes -> checked :class:`~sim.world.World`, or a :class:`WorldError`.

Whatever a file holds (not JSON, binary, another encoding, NaN, deep nesting, unknown fields,
a gigabyte), the only exception that leaves here for bad input is :class:`WorldError`, whose
``problems`` say which field, what was expected and what was found.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import re
import threading
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from sim.validate import validate_world
from sim.world import NAME_PATTERN, Problem, ProblemsError, World

__all__ = [
    "MAX_FILE_BYTES",
    "WORLDS_DIR",
    "Problem",
    "WorldError",
    "list_worlds",
    "load_world",
    "parse_world",
]

WORLDS_DIR = Path(__file__).resolve().parent.parent / "worlds"
"""The shipped worlds (``worlds/<name>.json``)."""
MAX_FILE_BYTES = 5 * 1024 * 1024
"""Largest world file we read (5 MiB)."""
MAX_DEPTH = 32
"""Deepest JSON nesting a world file may have (a world needs 5 levels)."""
MAX_REPORTED = 50
"""At most this many problems are reported per file (the last one says how many were left)."""


class WorldError(ValueError):
    """A world file that cannot be used; ``problems`` lists everything found wrong with it."""

    def __init__(self, source: str, problems: list[Problem]) -> None:
        self.source = source
        self.problems = problems
        super().__init__(self.lines()[0] if problems else source)

    def lines(self) -> list[str]:
        """One line per problem, each starting with the file name."""
        return [f"{self.source}: {problem}" for problem in self.problems]

    def __str__(self) -> str:
        first = self.lines()[0] if self.problems else self.source
        more = len(self.problems) - 1
        return first if more <= 0 else f"{first} (and {more} more problem{'s' * (more > 1)})"


def list_worlds() -> list[str]:
    """Names of the shipped worlds, sorted."""
    return sorted(p.stem for p in WORLDS_DIR.glob("*.json") if re.fullmatch(NAME_PATTERN, p.stem))


def resolve_world_path(path_or_name: str | Path) -> Path:
    """A bare shipped-world name (``"office"``) -> ``worlds/office.json``; else the path."""
    if isinstance(path_or_name, str) and re.fullmatch(NAME_PATTERN, path_or_name):
        shipped = WORLDS_DIR / f"{path_or_name}.json"
        if shipped.is_file() or not Path(path_or_name).exists():
            return shipped
    return Path(path_or_name)


def load_world(path_or_name: str | Path) -> World:
    """Read, parse and validate a world file or a shipped world by name."""
    path = resolve_world_path(path_or_name)
    source = path.name if path.parent == WORLDS_DIR else str(path)
    return parse_world(_read_capped(path, source), source)


def _read_capped(path: Path, source: str) -> bytes:
    def fail(expected: str, found: str) -> WorldError:
        return WorldError(source, [Problem("file", expected, found)])

    try:
        if not path.exists():
            shipped = list_worlds()
            close = difflib.get_close_matches(path.stem, shipped, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise fail(f"an existing world file or a shipped world ({', '.join(shipped)})",
                       f"no such file{hint}")
        if path.is_dir():
            raise fail("a world file", "a directory")
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise fail(f"at most {MAX_FILE_BYTES} bytes (5 MiB)", f"{size} bytes")
        with path.open("rb") as file:
            data = file.read(MAX_FILE_BYTES + 1)  # a special file may grow past its stat size
    except OSError as error:
        raise fail("a readable file", error.strerror or type(error).__name__) from None
    return data


KNOWN_VALID_SIZE = 256
"""How many distinct valid world files :func:`parse_world` remembers having checked."""

_known_valid: dict[bytes, None] = {}  # digests of bytes that parsed and validated, oldest first
_known_lock = threading.Lock()


def parse_world(data: bytes, source: str) -> World:
    """Parse world JSON from ``data`` (``source`` names it in messages) and validate it.

    Checking a world (its JSON tree, then the geometry: about 15 ms for office) depends on its
    bytes alone, so bytes that were checked before and found valid are only parsed again
    (0.1 ms): a sweep loads the same few worlds in hundreds of jobs. Every call returns a new
    :class:`World`, so no caller shares another's lists.
    """
    digest = hashlib.blake2b(data, digest_size=16).digest()
    with _known_lock:
        known = digest in _known_valid
    if known:
        return World.model_validate_json(_decode(data, source))
    world = _parse_model(data, source)
    problems = validate_world(world)
    if problems:
        raise WorldError(source, _capped(problems))
    with _known_lock:
        _known_valid[digest] = None
        while len(_known_valid) > KNOWN_VALID_SIZE:
            del _known_valid[next(iter(_known_valid))]
    return world


def _parse_model(data: bytes, source: str) -> World:
    if len(data) > MAX_FILE_BYTES:
        raise WorldError(
            source, [Problem("file", f"at most {MAX_FILE_BYTES} bytes", f"{len(data)} bytes")]
        )
    text = _decode(data, source)
    tree = _load_json(text, source)
    problems = _tree_problems(tree)
    if problems:
        raise WorldError(source, _capped(problems))
    try:
        return World.model_validate_json(text)
    except ValidationError as error:
        raise WorldError(source, _capped(_pydantic_problems(error))) from None
    except (RecursionError, ValueError) as error:  # pragma: no cover - guarded by the tree walk
        raise WorldError(source, [Problem("file", "a valid world", type(error).__name__)]) from None


def _decode(data: bytes, source: str) -> str:
    if not data.strip():
        raise WorldError(source, [Problem("file", "a JSON world document", "an empty file")])
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise WorldError(
            source,
            [Problem(f"byte {error.start}", "UTF-8 text", f"byte 0x{data[error.start]:02x}")],
        ) from None


class _NonFinite(float):
    """Stands in for a ``NaN``/``Infinity`` literal so the tree walk can say where it was."""

    literal: str

    def __new__(cls, literal: str) -> _NonFinite:
        value = super().__new__(cls, math.nan)
        value.literal = literal
        return value


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    result: dict[str, Any] = {}
    for key, value in pairs:
        if key in result:
            raise _DuplicateKey(key)
        result[key] = value
    return result


class _DuplicateKey(Exception):
    pass


def _load_json(text: str, source: str) -> Any:
    def fail(location: str, expected: str, found: str) -> WorldError:
        return WorldError(source, [Problem(location, expected, found)])

    try:
        return json.loads(text, parse_constant=_NonFinite, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as error:
        where = f"line {error.lineno} column {error.colno}"
        raise fail(where, "valid JSON", error.msg.lower()) from None
    except ValueError as error:  # e.g. an integer literal of more than 4300 digits
        raise fail("file", "numbers of ordinary size", str(error)[:80]) from None
    except RecursionError:
        raise fail("file", f"JSON nested at most {MAX_DEPTH} levels deep", "deeper") from None
    except _DuplicateKey as error:
        raise fail("file", "each key once per object", f"key {str(error)[:60]!r} twice") from None


def _tree_problems(tree: Any) -> list[Problem]:
    """Non-finite numbers (NaN, Infinity, 1e999) and excessive nesting, with their location."""
    problems: list[Problem] = []
    stack: list[tuple[Any, str, int]] = [(tree, "", 0)]
    while stack and len(problems) <= MAX_REPORTED:
        node, where, depth = stack.pop()
        if depth > MAX_DEPTH:
            problems.append(
                Problem(where or "file", f"JSON nested at most {MAX_DEPTH} levels deep", "deeper")
            )
        elif isinstance(node, dict):
            items = [(v, _join(where, k), depth + 1) for k, v in node.items()]
            stack.extend(reversed(items))
        elif isinstance(node, list):
            stack.extend(reversed([(v, _join(where, i), depth + 1) for i, v in enumerate(node)]))
        elif isinstance(node, float) and not math.isfinite(node):
            if isinstance(node, _NonFinite):
                found = node.literal
            else:
                found = "a number too large to be finite"
            problems.append(Problem(where or "file", "a finite number", found))
    return problems


_EXPECTED = {
    "missing": "this field (it is required)",
    "extra_forbidden": "no such field (unknown fields are not allowed)",
    "finite_number": "a finite number",
    "float_type": "a number",
    "int_type": "an integer",
    "bool_type": "true or false",
    "string_type": "a string",
    "list_type": "a list",
    "tuple_type": "a list [x, y]",
    "model_type": "an object",
    "dict_type": "an object",
    "model_attributes_type": "an object",
    "literal_error": "1 (the only schema_version)",
    "json_type": "a JSON object",
}


def _join(where: str, key: int | str) -> str:
    """``walls`` + 3 -> ``walls[3]``; + ``end`` -> ``.end``; odd keys are quoted."""
    if isinstance(key, int):
        return f"{where}[{key}]"
    if re.fullmatch(r"[A-Za-z_$][A-Za-z0-9_$-]{0,63}", key):
        return f"{where}.{key}" if where else key
    return f"{where}[{json.dumps(key[:40])}]"


def _format_location(loc: tuple[int | str, ...]) -> str:
    text = ""
    for part in loc:
        text = _join(text, part)
    return text


def _describe(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return f"an object with {len(value)} key{'s' * (len(value) != 1)}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, str):
        return f"the string {value[:40]!r}" + ("..." if len(value) > 40 else "")
    return repr(value)[:60]


def _pydantic_problems(error: ValidationError) -> list[Problem]:
    problems: list[Problem] = []
    for item in error.errors(include_url=False):
        location = _format_location(tuple(item["loc"]))
        nested = (item.get("ctx") or {}).get("error")
        if isinstance(nested, ProblemsError):
            for problem in nested.problems:
                joined = f"{location}.{problem.location}" if location else problem.location
                problems.append(Problem(joined, problem.expected, problem.found))
            continue
        kind = item["type"]
        expected = _EXPECTED.get(kind) or _expected_by_context(kind, item.get("ctx") or {}) \
            or _from_message(item["msg"])
        found = "nothing" if kind == "missing" else _describe(item.get("input"))
        if kind == "extra_forbidden":
            found = f"unknown field {str(item['loc'][-1])[:40]!r}"
        problems.append(Problem(location or "file", expected, found))
    return problems


NAME_RULE = ("1 to 64 characters: lower-case letters a-z, digits, '-' and '_', starting with "
             "a letter or digit")


def _expected_by_context(kind: str, ctx: dict[str, Any]) -> str | None:
    """What pydantic's message says in validator wording ("List should have at least 1 item
    after validation, not 0"; a name's regular expression), said plainly."""
    if kind == "string_pattern_mismatch" and ctx.get("pattern") == NAME_PATTERN:
        return NAME_RULE
    for bound, word in (("min_length", "at least"), ("max_length", "at most")):
        count = ctx.get(bound)
        if kind in ("too_short", "too_long") and isinstance(count, int):
            return f"{word} {count} item{'s' * (count != 1)}"
    return None


_MESSAGE_PREFIXES = (
    ("Input should be ", ""),
    ("Value should have ", "a value with "),
    ("String should ", "a string that should "),
    ("List should have ", "a list with "),
)


def _from_message(message: str) -> str:
    """Pydantic's 'Input should be greater than 0' -> 'greater than 0'."""
    for prefix, replacement in _MESSAGE_PREFIXES:
        if message.startswith(prefix):
            return replacement + message[len(prefix) :]
    return message[:1].lower() + message[1:] if message else "a valid value"


def _capped(problems: list[Problem]) -> list[Problem]:
    if len(problems) <= MAX_REPORTED:
        return problems
    left = len(problems) - MAX_REPORTED + 1
    return [*problems[: MAX_REPORTED - 1], Problem("file", "fewer problems", f"{left} more")]
