"""Learned policies on disk: ``policy.npz``, numpy arrays only, loaded without pickle.

Keys (see docs/architecture.md): ``format``, ``meta`` (a JSON string), ``obs_landmarks``
(n, num_rays) int32, ``obs_rlpr`` (n,) int32, ``q`` (n, A) float64 (tabular values or
GRLPR's fine tiling), ``coarse`` (2**bits, A) float64 (GRLPR's coarse tiling; zeros for a
tabular policy).
"""

from __future__ import annotations

import json
import math
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rlpr.qtable import QTable, table_from_rows
from rlpr.regions import num_bits
from sim.atomic import atomic_write_bytes
from sim.config import SimConfig

POLICY_FORMAT = "rlpr-lab-policy/1"
MAX_POLICY_BYTES = 256 * 1024 * 1024
MAX_POLICY_ARRAYS_BYTES = 256 * 1024 * 1024
"""The most a policy file's arrays may hold, unpacked (the largest policy trained here is a
few MB): a small file whose arrays unpack, or claim to unpack, to more is refused before
numpy allocates them."""
MAX_META_DEPTH = 32
"""The deepest a policy's meta JSON may nest (as for world files)."""


@dataclass
class Policy:
    table: QTable
    meta: dict[str, Any]

    @property
    def grlpr(self) -> bool:
        return bool(self.meta.get("grlpr", False))

    @property
    def variant(self) -> str:
        return str(self.meta.get("variant", "eq1"))

    @property
    def num_rays(self) -> int:
        return int(self.table.keys.shape[1] - 1)

    def rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(landmark vectors, psi_r codes, Q-values) of the visited observations."""
        n = self.table.num_rows
        keys = self.table.keys[:n]
        return keys[:, :-1], keys[:, -1].astype(np.int64), self.table.values[:n]

    def effective_q(self) -> np.ndarray:
        """Q(o, a) of every visited observation (fine + coarse for GRLPR)."""
        _, codes, q = self.rows()
        return q + self.table.coarse[codes] if self.grlpr else q.copy()


MAX_SCANS: int = next(m.max_length for m in SimConfig.model_fields["ray_angles"].metadata
                      if hasattr(m, "max_length"))
"""The most landmark scans a simulator has (SimConfig.ray_angles' length)."""


def check_meta(meta: object, source: str) -> dict[str, Any]:
    """``meta`` of a policy file, its known fields checked (the loaders' readers call
    ``.get`` on ``train_config``, ``int`` on ``num_rays``, size a table by it): ValueError
    naming the file, the field, what was expected and what was found. A hand-edited field
    gave a traceback, a 60 GB allocation, or was taken as it was ("grlpr": "yes")."""
    if not isinstance(meta, dict):
        raise ValueError(f"{source}: meta: expected a JSON object, found {type(meta).__name__}")
    checks: list[tuple[str, object, str, bool]] = [  # field, value, expected, whether it is
        ("variant", meta.get("variant", "eq1"), "'eq1' or 'split'",
         meta.get("variant", "eq1") in ("eq1", "split")),
        ("grlpr", meta.get("grlpr", False), "true or false",
         isinstance(meta.get("grlpr", False), bool)),
        ("num_rays", meta.get("num_rays", 7), f"an integer 1 to {MAX_SCANS}",
         _integer_in(meta.get("num_rays", 7), 1, MAX_SCANS)),
        ("num_actions", meta.get("num_actions", 3), "an integer 3 to 5",
         _integer_in(meta.get("num_actions", 3), 3, 5)),
        ("near_depth", meta.get("near_depth", 1.0), _DEPTH, _depth(meta.get("near_depth", 1.0))),
    ]
    from rlpr.readings import reading_names

    reading = meta.get("reading")
    checks.append(("reading", reading, f"null or one of {', '.join(reading_names())}",
                   reading is None or reading in reading_names()))
    train = meta.get("train_config", {})
    checks.append(("train_config", train, "a JSON object", isinstance(train, dict)))
    if isinstance(train, dict):
        checks += [(f"train_config.{part}", train[part], "a JSON object",
                    isinstance(train[part], dict)) for part in ("sim", "learn") if part in train]
        checks.append(("train_config.near_depth", train.get("near_depth", 1.0), _DEPTH,
                       _depth(train.get("near_depth", 1.0))))
    for field, value, expected, ok in checks:
        if not ok:
            raise ValueError(f"{source}: meta.{field}: expected {expected}, found {value!r:.60}")
    return meta


_DEPTH = "a depth in metres, above 0 and at most 5"


def _integer_in(value: object, low: int, high: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high


def _depth(value: object) -> bool:
    return (isinstance(value, int | float) and not isinstance(value, bool)
            and math.isfinite(value) and 0 < value <= 5)


def policy_bytes(table: QTable, meta: dict[str, Any]) -> bytes:
    import io

    n = table.num_rows
    buffer = io.BytesIO()
    np.savez_compressed(
        buffer,
        format=np.array(POLICY_FORMAT),
        meta=np.array(json.dumps(meta, sort_keys=True)),
        obs_landmarks=table.keys[:n, :-1].astype(np.int32),
        obs_rlpr=table.keys[:n, -1].astype(np.int32),
        q=table.values[:n],
        coarse=table.coarse,
    )
    return buffer.getvalue()


def save_policy(path: Path, table: QTable, meta: dict[str, Any]) -> None:
    atomic_write_bytes(Path(path), policy_bytes(table, meta))


def check_arrays(path: Path, source: str) -> None:
    """Refuse, before numpy loads anything, an npz whose arrays would not fit the limits:
    more than :data:`MAX_POLICY_ARRAYS_BYTES` unpacked, a header that claims a larger array
    than its member holds (numpy allocates what the header says: 1 TiB for a 480 kB file), or
    an array of Python objects (pickles, never loaded). ValueError names the array."""
    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
            total = sum(member.file_size for member in members)
            if total > MAX_POLICY_ARRAYS_BYTES:
                raise ValueError(f"{source}: its arrays unpack to {total} bytes; at most "
                                 f"{MAX_POLICY_ARRAYS_BYTES}")
            for member in members:
                if member.filename.endswith(".npy"):
                    with archive.open(member) as stream:
                        _check_header(stream, member, source)
    except (zipfile.BadZipFile, EOFError, zlib.error, NotImplementedError,
            RuntimeError) as error:  # RuntimeError: an encrypted member
        raise ValueError(f"{source}: not a readable npz archive ({error})") from None


def _check_header(stream: Any, member: zipfile.ZipInfo, source: str) -> None:
    name = member.filename.removesuffix(".npy")
    readers = {(1, 0): np.lib.format.read_array_header_1_0,
               (2, 0): np.lib.format.read_array_header_2_0}
    try:
        version = np.lib.format.read_magic(stream)
        if version not in readers:
            raise ValueError(f"expected .npy version 1.0 or 2.0, found {version}")
        shape, _, dtype = readers[version](stream)
    except (ValueError, EOFError, SyntaxError, TypeError) as error:
        raise ValueError(f"{source}: array {name!r}: not a readable .npy header "
                         f"({error})") from None
    if dtype.hasobject:
        raise ValueError(f"{source}: array {name!r}: holds Python objects (pickled data), "
                         "which rlpr-lab never loads")
    claimed = math.prod(shape) * dtype.itemsize
    if claimed > member.file_size:
        raise ValueError(f"{source}: array {name!r}: its header claims shape {shape} "
                         f"({claimed} bytes), but the file holds {member.file_size} bytes")


def parse_meta_json(text: str, source: str) -> Any:
    """The meta string's JSON; ValueError naming the file when it is not JSON or nests
    deeper than :data:`MAX_META_DEPTH` (Python's parser ends in a RecursionError)."""
    depth = 0
    for char in text:  # brackets inside strings count too: a bound, not a parser
        if char in "[{":
            depth += 1
            if depth > MAX_META_DEPTH:
                raise ValueError(f"{source}: meta: expected JSON nested at most "
                                 f"{MAX_META_DEPTH} levels deep")
        elif char in "]}":
            depth -= 1
    try:
        return json.loads(text)
    except ValueError as error:  # bad JSON, or an integer of more than 4300 digits
        raise ValueError(f"{source}: meta: expected a JSON object, found text that is not "
                         f"JSON ({_first_line(error)})") from None


def _first_line(error: BaseException) -> str:
    return str(error).splitlines()[0] if str(error) else type(error).__name__


def _array(data: Any, key: str, source: str) -> np.ndarray:
    if key not in data.files:
        raise ValueError(f"{source}: missing array {key!r}; is this an rlpr-lab policy file?")
    try:
        return data[key]
    except ValueError as error:  # e.g. an object array, which only pickle could load
        raise ValueError(f"{source}: array {key!r}: {error}") from None


def load_policy(path: Path) -> Policy:
    """Load and check a policy file; raises ValueError naming what is wrong."""
    source = str(path)
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{source}: no such file")
    if path.stat().st_size > MAX_POLICY_BYTES:
        raise ValueError(f"{source}: larger than {MAX_POLICY_BYTES // 2**20} MiB")
    if not zipfile.is_zipfile(path):  # np.load would try a .npy array or pickle instead
        raise ValueError(f"{source}: not a readable policy file (not an npz archive)")
    check_arrays(path, source)
    try:
        with np.load(path, allow_pickle=False) as data:
            fmt = str(_array(data, "format", source))
            if fmt != POLICY_FORMAT:
                raise ValueError(f"{source}: format: expected {POLICY_FORMAT!r}, found {fmt!r}")
            meta = parse_meta_json(str(_array(data, "meta", source)), source)
            landmarks = _array(data, "obs_landmarks", source)
            codes = _array(data, "obs_rlpr", source)
            q = _array(data, "q", source)
            coarse = _array(data, "coarse", source)
    except (OSError, zipfile.BadZipFile, EOFError, zlib.error) as error:
        raise ValueError(f"{source}: not a readable policy file ({error})") from None
    meta = check_meta(meta, source)
    for field, array in (("num_rays", landmarks), ("num_actions", q)):  # as the table is
        if field in meta and array.ndim == 2 and meta[field] != array.shape[1]:
            raise ValueError(f"{source}: meta.{field} is {meta[field]}, but the table has "
                             f"{array.shape[1]} ({'obs_landmarks' if field == 'num_rays' else 'q'}"
                             f" columns)")
    if not meta.get("grlpr", False) and coarse.size and np.any(coarse != 0):
        raise ValueError(f"{source}: meta.grlpr is false, but the coarse tiling holds learned "
                         "values (a GRLPR table): say \"grlpr\": true, or zero 'coarse'")
    variant = meta.get("variant", "eq1")
    codes_needed = 1 << num_bits(variant)
    if coarse.ndim != 2 or coarse.shape[0] != codes_needed:
        raise ValueError(f"{source}: coarse: expected {codes_needed} rows for variant "
                         f"{variant!r}, found shape {coarse.shape}")
    return Policy(_table_from_arrays(landmarks, codes, q, coarse, source), meta)


def _table_from_arrays(landmarks: np.ndarray, codes: np.ndarray, q: np.ndarray,
                       coarse: np.ndarray, source: str) -> QTable:
    for name, array, kind in (("obs_landmarks", landmarks, np.integer),
                              ("obs_rlpr", codes, np.integer), ("q", q, np.floating),
                              ("coarse", coarse, np.floating)):
        if not np.issubdtype(array.dtype, kind):
            expected = "integers" if kind is np.integer else "floating-point numbers"
            raise ValueError(f"{source}: {name}: expected {expected}, found dtype {array.dtype}")
    if landmarks.ndim != 2 or codes.shape != (landmarks.shape[0],):
        raise ValueError(f"{source}: obs_landmarks (n, rays) and obs_rlpr (n,) do not match")
    if q.ndim != 2 or q.shape[0] != landmarks.shape[0] or coarse.ndim != 2:
        raise ValueError(f"{source}: q must be (n, actions) and coarse (codes, actions)")
    if q.shape[1] != coarse.shape[1] or not 3 <= q.shape[1] <= 5:
        raise ValueError(f"{source}: expected 3 to 5 actions, found {q.shape[1]}")
    if not (np.isfinite(q).all() and np.isfinite(coarse).all()):
        raise ValueError(f"{source}: Q-values must be finite")
    if codes.size and (codes.min() < 0 or codes.max() >= coarse.shape[0]):
        raise ValueError(f"{source}: obs_rlpr codes outside 0..{coarse.shape[0] - 1}")
    keys = np.concatenate([landmarks.astype(np.int32), codes.astype(np.int32)[:, None]], 1)
    return table_from_rows(keys, q.astype(np.float64), coarse.astype(np.float64))
