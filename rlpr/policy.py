"""Policy files on disk, the one place their format is defined: numpy ``.npz`` archives of plain
arrays, loaded without pickle. Every file has ``format`` (:data:`POLICY_FORMAT`) and ``meta``
(a JSON string); see docs/architecture.md. Two kinds:

* a learned policy (:func:`save_policy`, :func:`load_policy`): ``obs_landmarks``
  (n, num_rays) int32, ``obs_rlpr`` (n,) int32, ``q`` (n, A) float64 (tabular values or
  GRLPR's fine tiling), ``coarse`` (2**bits, A) float64 (GRLPR's coarse tiling; zeros for a
  tabular policy);
* a transferred policy over psi_r alone, ``meta.kind = "rlpr-only"`` (:func:`save_transferred`,
  :func:`load_transferred`; the equations that make one are :mod:`rlpr.transfer`): ``q_rlpr``
  (2**bits, A) float64, ``support`` (2**bits,) int64 and ``has_data`` (2**bits, A) bool.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from rlpr.qtable import QTable, table_from_rows
from rlpr.regions import num_bits
from rlpr.transfer import TransferredPolicy, vote_transfer, weighted_transfer
from sim.atomic import atomic_write, atomic_write_bytes
from sim.config import SimConfig

POLICY_FORMAT = "rlpr-lab-policy/1"
"""The ``format`` value of every policy file (docs/architecture.md)."""
RLPR_ONLY_KIND = "rlpr-only"
"""The ``kind`` in ``meta`` of a policy over psi_r alone."""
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

    def transferred(self, method: Literal["vote", "weighted"] = "vote") -> TransferredPolicy:
        """pi' over psi_r alone from the visited observations: Eq. (5) (``"vote"``) or
        Eq. (2) (``"weighted"``) of :mod:`rlpr.transfer`."""
        _, codes, _ = self.rows()
        transfer = vote_transfer if method == "vote" else weighted_transfer
        return transfer(codes, self.effective_q(), self.table.coarse.shape[0])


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


COMPRESS_LEVEL = 1
"""zlib level of a learned policy's archive. numpy's ``savez_compressed`` uses 6; level 1
writes the tables of a sweep's checkpoints 3.2x faster for 13 % more bytes (108 policies of
``reproduce all --quick``: 2.5 s and 94 MB against 8.1 s and 83 MB). Any level reads the same."""


def policy_bytes(table: QTable, meta: dict[str, Any]) -> bytes:
    """The policy file of ``table`` (docs/architecture.md): an ``.npz`` as ``np.load`` reads it."""
    import io

    n = table.num_rows
    arrays = {
        "format": np.array(POLICY_FORMAT),
        "meta": np.array(json.dumps(meta, sort_keys=True)),
        "obs_landmarks": table.keys[:n, :-1].astype(np.int32),
        "obs_rlpr": table.keys[:n, -1].astype(np.int32),
        "q": table.values[:n],
        "coarse": table.coarse,
    }
    buffer = io.BytesIO()
    deflated = zipfile.ZIP_DEFLATED
    with zipfile.ZipFile(buffer, "w", deflated, compresslevel=COMPRESS_LEVEL) as archive:
        for name, array in arrays.items():  # what savez_compressed writes, at our level
            with archive.open(f"{name}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(array), allow_pickle=False)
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


# --- the rlpr-only policy file ----------------------------------------------------------------


def _is_power_of_two(n: int) -> bool:
    return n >= 1 and n & (n - 1) == 0


def save_transferred(
    path: str | os.PathLike[str], policy: TransferredPolicy, meta: dict[str, Any]
) -> None:
    """Write ``policy`` as an "rlpr-only" policy file (docs/architecture.md), atomically.

    Keys: ``format``, ``meta`` (JSON with ``kind = "rlpr-only"``), ``q_rlpr``, ``support``, and
    ``has_data`` (not in the contract; :func:`load_transferred` does not require it). The file
    is written to a temporary file in the same folder, fsynced, then moved over ``path``.
    """
    if meta.get("kind", RLPR_ONLY_KIND) != RLPR_ONLY_KIND:
        raise ValueError(f"meta['kind']: expected {RLPR_ONLY_KIND!r}, got {meta['kind']!r}")
    meta_text = json.dumps({**meta, "kind": RLPR_ONLY_KIND}, sort_keys=True)
    q_rlpr = np.ascontiguousarray(policy.q, dtype=np.float64)
    support = np.ascontiguousarray(policy.support, dtype=np.int64)
    has_data = np.ascontiguousarray(policy.has_data, dtype=np.bool_)
    _check_rlpr_arrays(q_rlpr, support, has_data, where="policy")
    atomic_write(Path(path), lambda handle: np.savez(
        handle,
        format=np.array(POLICY_FORMAT),
        meta=np.array(meta_text),
        q_rlpr=q_rlpr,
        support=support,
        has_data=has_data,
    ))


def load_transferred(path: str | os.PathLike[str]) -> tuple[TransferredPolicy, dict[str, Any]]:
    """Read an "rlpr-only" policy file; returns the policy and its meta.

    Raises ``ValueError`` naming the file, the key, what was expected and what was found for
    anything malformed; a missing file raises ``FileNotFoundError``.
    """
    where = str(path)
    arrays = _read_npz(path, where)
    for key in ("format", "meta", "q_rlpr", "support"):
        if key not in arrays:
            raise ValueError(f"{where}: missing key {key!r} (found {sorted(arrays)})")
    fmt = _scalar_string(arrays["format"], where, "format")
    if fmt != POLICY_FORMAT:
        raise ValueError(f"{where}: key 'format': expected {POLICY_FORMAT!r}, got {fmt!r}")
    meta = _parse_rlpr_meta(_scalar_string(arrays["meta"], where, "meta"), where)
    q_rlpr, support = arrays["q_rlpr"], arrays["support"]
    has_data = arrays.get("has_data")
    if has_data is None:
        has_data = q_rlpr != 0 if q_rlpr.ndim == 2 else np.zeros(q_rlpr.shape, dtype=bool)
    _check_rlpr_arrays(q_rlpr, support, has_data, where=where)
    policy = TransferredPolicy(q=q_rlpr, support=support, has_data=has_data)
    if "num_actions" in meta and meta["num_actions"] != policy.num_actions:
        raise ValueError(
            f"{where}: meta 'num_actions' is {meta['num_actions']!r} "
            f"but 'q_rlpr' has {policy.num_actions} columns"
        )
    return policy, meta


def _read_npz(path: str | os.PathLike[str], where: str) -> dict[str, NDArray[Any]]:
    if Path(path).is_file():
        if not zipfile.is_zipfile(path):  # np.load would try a .npy array or a pickle
            with open(path, "rb") as stream:
                npy = stream.read(6) == b"\x93NUMPY"
            raise ValueError(f"{where}: expected an npz policy file (a zip archive), "
                             + ("got a single .npy array" if npy else "found other bytes"))
        check_arrays(Path(path), where)
    try:
        data = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise
    except (OSError, EOFError, ValueError, zipfile.BadZipFile) as error:
        raise ValueError(
            f"{where}: expected an npz policy file, could not read it: {error}"
        ) from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ValueError(f"{where}: expected an npz policy file, got a single .npy array")
    with data:
        try:
            return {key: data[key] for key in data.files}
        except (OSError, EOFError, ValueError, zipfile.BadZipFile) as error:
            raise ValueError(
                f"{where}: expected plain arrays (no pickled objects), could not read: {error}"
            ) from None


def _scalar_string(value: NDArray[Any], where: str, key: str) -> str:
    if value.shape != () or value.dtype.kind != "U":
        raise ValueError(
            f"{where}: key {key!r}: expected a string, got dtype {value.dtype} shape {value.shape}"
        )
    return str(value)


def _parse_rlpr_meta(text: str, where: str) -> dict[str, Any]:
    meta = parse_meta_json(text, where)
    if not isinstance(meta, dict):
        raise ValueError(f"{where}: key 'meta': expected a JSON object, got {type(meta).__name__}")
    check_meta(meta, where)
    if meta.get("kind") != RLPR_ONLY_KIND:
        raise ValueError(
            f"{where}: key 'meta': expected kind {RLPR_ONLY_KIND!r}, got {meta.get('kind')!r}"
        )
    return meta


def _check_rlpr_arrays(
    q_rlpr: NDArray[Any], support: NDArray[Any], has_data: NDArray[Any], where: str
) -> None:
    """Dtypes, shapes and consistency of the three arrays of an rlpr-only policy."""
    if q_rlpr.dtype != np.float64 or q_rlpr.ndim != 2 or q_rlpr.shape[1] == 0:
        raise ValueError(
            f"{where}: key 'q_rlpr': expected float64 (2**bits, A) with A >= 1, "
            f"got {q_rlpr.dtype} {q_rlpr.shape}"
        )
    num_codes = q_rlpr.shape[0]
    if not _is_power_of_two(num_codes):
        raise ValueError(f"{where}: key 'q_rlpr': expected 2**bits rows, got {num_codes}")
    if not np.isfinite(q_rlpr).all():
        raise ValueError(f"{where}: key 'q_rlpr': expected finite values, found NaN or infinity")
    if support.dtype != np.int64 or support.shape != (num_codes,):
        raise ValueError(
            f"{where}: key 'support': expected int64 ({num_codes},), "
            f"got {support.dtype} {support.shape}"
        )
    if (support < 0).any():
        raise ValueError(f"{where}: key 'support': expected counts >= 0, found {support.min()}")
    if has_data.dtype != np.bool_ or has_data.shape != q_rlpr.shape:
        raise ValueError(
            f"{where}: key 'has_data': expected bool {q_rlpr.shape}, "
            f"got {has_data.dtype} {has_data.shape}"
        )
    if (q_rlpr[~has_data] != 0).any():
        raise ValueError(f"{where}: key 'q_rlpr': found non-zero values where 'has_data' is False")
    if (has_data.any(axis=1) != (support > 0)).any():
        raise ValueError(
            f"{where}: key 'support': expected > 0 exactly for the codes with data, found "
            f"{int((has_data.any(axis=1) != (support > 0)).sum())} codes that disagree"
        )
