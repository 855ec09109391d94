"""Parquet artifacts of the workflow: atomic writes, and reads that check what they get.

docs/modules.md (roadest.artifact_files) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import secrets
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

if TYPE_CHECKING:  # for the hints only: pyarrow imports pandas itself when it converts arrays
    import pandas as pd

PREFIX = "roadest."
FORMAT = 1
"""Version of the artifact layout, stored as ``roadest.format``."""

ERRORS_COLUMNS = {
    "road_class": pa.string(),
    "param": pa.string(),
    "var_pct": pa.float64(),
    "speed_kmh": pa.float64(),
    "snr_db": pa.float64(),
    "condition": pa.string(),
    "sensors": pa.string(),
    "estimator": pa.string(),
    "oracle": pa.bool_(),
    "sample": pa.int64(),
    "shard": pa.int64(),
    "relative_error": pa.float64(),
    "rms_error": pa.float64(),
    "gd_error": pa.float64(),
    "correlation": pa.float64(),
    "flag": pa.bool_(),
    "converged": pa.bool_(),
    "bounded": pa.bool_(),
    "m1": pa.float64(),
    "k1": pa.float64(),
    "c1": pa.float64(),
    "iri_true": pa.float64(),
    "iri_est": pa.float64(),
    "iri_error": pa.float64(),
    "class_true": pa.string(),
    "class_est": pa.string(),
    "class_hit": pa.bool_(),
}
"""The errors table's columns and types (the shared data contract)."""

SCHEMAS = {
    "roads": {"sample": pa.int64(), "shard": pa.int64()},
    "responses": {
        "sample": pa.int64(),
        "shard": pa.int64(),
        "m1": pa.float64(),
        "k1": pa.float64(),
        "c1": pa.float64(),
        "bounded": pa.bool_(),
    },
    "noisy": {"sample": pa.int64(), "shard": pa.int64()},
    "truth": {
        "sample": pa.int64(),
        "shard": pa.int64(),
        "iri_true": pa.float64(),
        "gd_true": pa.float64(),
        "class_true": pa.string(),
    },
    "estimates": {
        "sample": pa.int64(),
        "shard": pa.int64(),
        "flag": pa.bool_(),
        "converged": pa.bool_(),
    },
    "examples": {
        "sample": pa.int64(),
        "shard": pa.int64(),
        "flag": pa.bool_(),
        "converged": pa.bool_(),
    },
    "errors": ERRORS_COLUMNS,
}
"""Scalar columns each stage's artifact must hold, with their types."""

SERIES_TYPE = pa.list_(pa.float32())


@dataclasses.dataclass(frozen=True)
class Artifact:
    """An artifact read back and checked.

    Attributes
    ----------
    path : str
        The file.
    table : pyarrow.Table
        Its contents.
    meta : dict
        Its ``roadest.*`` metadata, decoded (key without the prefix -> value).
    """

    path: str
    table: pa.Table

    meta: dict

    @property
    def n_rows(self) -> int:
        """Number of rows (samples)."""
        return self.table.num_rows

    def _scalar_names(self) -> list[str]:
        return [f.name for f in self.table.schema if not pa.types.is_list(f.type)]

    def frame(self) -> pd.DataFrame:
        """The scalar (non-list) columns as a DataFrame."""
        return self.table.select(self._scalar_names()).to_pandas()

    def columns(self) -> dict[str, np.ndarray]:
        """The scalar (non-list) columns as NumPy arrays (strings as ``str`` arrays)."""
        out = {}
        for name in self._scalar_names():
            col = self.table.column(name)
            out[name] = (
                col.to_numpy().astype(str) if pa.types.is_string(col.type) else col.to_numpy()
            )
        return out

    def series(self, name: str, dtype=np.float64) -> np.ndarray:
        """A list<float32> column as an array of shape ``(rows, n)``: float64 by default;
        ``dtype=np.float32`` returns a read-only view of the Arrow buffer (no copy)."""
        return series_array(self.table, name, self.path, dtype)


def _series_layout(table: pa.Table, name: str, path: str) -> tuple[pa.Array, np.ndarray]:
    """The list column ``name`` (one chunk) and its offsets, checked: present, a list type, no
    nulls, every row of one length. Looks at the offsets only, never converts the values."""
    if name not in table.column_names:
        raise ValueError(f"{path}: missing series column {name!r}")
    col = table.column(name)
    col = col.chunk(0) if col.num_chunks == 1 else col.combine_chunks()
    if not pa.types.is_list(col.type):
        raise ValueError(f"{path}: column {name!r} must be list<float32>, got {col.type}")
    if col.null_count:
        raise ValueError(f"{path}: column {name!r} has {col.null_count} null row(s)")
    offsets = np.asarray(col.offsets)
    lengths = np.diff(offsets)
    if lengths.size and np.any(lengths != lengths[0]):
        raise ValueError(
            f"{path}: column {name!r} holds series of different lengths {sorted(set(lengths.tolist()))[:4]}"
        )
    return col, offsets


def series_array(table: pa.Table, name: str, path: str = "<table>", dtype=np.float64) -> np.ndarray:
    """A ``list<float32>`` column of ``table`` as a 2-D array of ``dtype`` (float64 by default;
    float32 is a view of the Arrow buffer, no copy); ``ValueError`` if ragged."""
    col, offsets = _series_layout(table, name, path)
    rows = len(offsets) - 1
    values = col.values.slice(offsets[0], offsets[-1] - offsets[0]).to_numpy(zero_copy_only=False)
    return values.astype(dtype, copy=False).reshape(
        rows, (offsets[-1] - offsets[0]) // rows if rows else 0
    )


def series_column(values) -> pa.Array:
    """A 2-D array ``(rows, n)`` as a ``list<float32>`` Arrow array (one list per row)."""
    arr = np.ascontiguousarray(np.asarray(values, dtype=np.float32))
    if arr.ndim != 2:
        raise ValueError(f"series must be 2-D (rows, n), got shape {arr.shape}")
    offsets = pa.array(np.arange(arr.shape[0] + 1, dtype=np.int32) * arr.shape[1], type=pa.int32())
    return pa.ListArray.from_arrays(offsets, pa.array(arr.ravel(), type=pa.float32()))


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[str]:
    """Write a file atomically: yield a temporary name beside ``path``, rename it on success.

    The caller writes the whole file to the yielded name (a hidden file in ``path``'s
    directory ending in ``.tmp``, so that what a killed process leaves behind never looks
    like a result: give writers that infer the format from the name the format
    explicitly). When the ``with`` block ends without an exception the file is renamed over
    ``path`` (:func:`os.replace`, atomic on POSIX), so a reader never sees a half-written
    file; on any exception the temporary file is removed and ``path`` is left as it was.

    Parameters
    ----------
    path : str or path-like
        The target file; its directory must exist.

    Yields
    ------
    str
        The temporary file name to write to.

    Examples
    --------
    >>> with atomic_path("table.csv") as tmp:  # doctest: +SKIP
    ...     frame.to_csv(tmp, index=False)
    """
    target = os.fspath(path)
    name = os.path.basename(target)
    tmp = os.path.join(
        os.path.dirname(os.path.abspath(target)),
        f".{name}.{os.getpid()}-{secrets.token_hex(4)}.tmp",
    )
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_columns(
    path: str | os.PathLike,
    columns: Mapping[str, object],
    metadata: Mapping[str, str] | None = None,
) -> None:
    """Write columns as a CSV or Parquet table (by the name's suffix), atomically.

    Parameters
    ----------
    path : str or path-like
        ``.csv`` (floats with 9 significant digits) or ``.parquet``.
    columns : mapping
        Column name -> 1-D values, all of one length.
    metadata : mapping of str to str, optional
        Key-value metadata stored in a Parquet file's schema (ignored for CSV).

    Raises
    ------
    ValueError
        Another suffix.
    OSError
        The file cannot be written (nothing is left behind).
    """
    import pandas as pd

    suffix = Path(path).suffix.lower()
    if suffix not in (".csv", ".parquet"):
        raise ValueError(f"output {os.fspath(path)} must end in .csv or .parquet")
    df = pd.DataFrame(dict(columns))
    with atomic_path(path) as tmp:
        if suffix == ".csv":
            df.to_csv(tmp, index=False, float_format="%.9g")
        else:
            table = pa.Table.from_pandas(df, preserve_index=False)
            if metadata:
                extra = {k.encode(): v.encode() for k, v in metadata.items()}
                table = table.replace_schema_metadata({**(table.schema.metadata or {}), **extra})
            pq.write_table(table, tmp)


def _encode(meta: dict) -> dict[bytes, bytes]:
    out = {}
    for k, v in meta.items():
        out[(PREFIX + str(k)).encode()] = json.dumps(v, sort_keys=True, allow_nan=True).encode()
    return out


def write_artifact(
    df: pd.DataFrame | pa.Table | Mapping[str, np.ndarray],
    path: str,
    metadata: dict,
    series: dict | None = None,
) -> None:
    """Write one artifact atomically.

    Parameters
    ----------
    df : pandas.DataFrame, pyarrow.Table or dict of 1-D arrays
        Scalar columns (and, for a Table, possibly series columns), one row per sample.
    path : str
        Target file (its directory is created).
    metadata : dict
        JSON-serialisable values (units, grids, cell keys, config hash); must contain
        ``"stage"``. Stored as ``roadest.<key>``.
    series : dict, optional
        Column name -> 2-D array ``(rows, n)``, stored as ``list<float32>``.
    """
    if "stage" not in metadata:
        raise ValueError("metadata must name the artifact's 'stage'")
    if isinstance(df, pa.Table):
        table = df
    elif isinstance(df, Mapping):
        table = pa.table({k: np.asarray(v) for k, v in df.items()})
    else:
        table = pa.Table.from_pandas(df.reset_index(drop=True), preserve_index=False)
    for i, field in enumerate(table.schema):
        if pa.types.is_large_string(field.type):  # pandas 3 strings: store as plain strings
            table = table.set_column(i, field.name, table.column(i).cast(pa.string()))
    for name, values in (series or {}).items():
        col = series_column(values)
        if len(col) != table.num_rows:
            raise ValueError(f"series {name!r} has {len(col)} rows, the frame {table.num_rows}")
        table = table.append_column(name, col)
    meta = dict(table.schema.metadata or {})
    meta.pop(b"pandas", None)
    meta.update(_encode({**metadata, "format": FORMAT, "rows": table.num_rows}))
    table = table.replace_schema_metadata(meta)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    # Dictionaries help only the string columns; float series compress best split by byte.
    strings = [f.name for f in table.schema if pa.types.is_string(f.type)]
    floats = [f.name for f in table.schema if pa.types.is_floating(f.type)]
    floats += [f"{f.name}.list.element" for f in table.schema if f.type.equals(SERIES_TYPE)]
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        pq.write_table(
            table,
            fh,
            compression="zstd",
            use_dictionary=strings or False,
            use_byte_stream_split=floats or False,
        )
        fh.flush()
        os.fsync(fh.fileno())


def read_meta(path: str) -> dict:
    """The decoded ``roadest.*`` metadata of an artifact; ``ValueError`` naming the file if absent."""
    try:
        schema = pq.read_schema(path)
    except (OSError, pa.ArrowException) as exc:
        raise ValueError(f"{path}: not a readable Parquet file ({exc})") from None
    return _decode_meta(schema, path)


def up_to_date(path: str, digest: str) -> bool:
    """True if ``path`` is a complete artifact written with the settings digest ``digest``
    (its ``config_hash``): a job whose outputs are updated in place makes only the others."""
    if not os.path.exists(path):
        return False
    try:
        return read_meta(path).get("config_hash") == digest
    except ValueError:  # unreadable or foreign: made again
        return False


def _decode_meta(schema: pa.Schema, path: str) -> dict:
    raw = schema.metadata or {}
    meta = {}
    for k, v in raw.items():
        if k.startswith(PREFIX.encode()):
            meta[k.decode()[len(PREFIX) :]] = json.loads(v.decode())
    if "stage" not in meta or "format" not in meta:
        raise ValueError(
            f"{path}: not a roadest artifact (no roadest.stage / roadest.format metadata)"
        )
    return meta


def _same(a, b) -> bool:
    if (
        isinstance(a, (int, float))
        and isinstance(b, (int, float))
        and not isinstance(a, bool)
        and not isinstance(b, bool)
    ):
        a, b = float(a), float(b)
        return a == b or (
            math.isfinite(a) and math.isfinite(b) and math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)
        )
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def read_artifact(
    path: str,
    expect_rows: int | None = None,
    expect_meta: dict | None = None,
    *,
    stage: str | None = None,
    series: tuple[str, ...] = (),
    only: bool = False,
) -> Artifact:
    """Read an artifact and check it; ``ValueError`` naming the file and what is wrong.

    Parameters
    ----------
    path : str
        The file.
    expect_rows : int, optional
        Required number of rows.
    expect_meta : dict, optional
        Metadata values the file must carry (grids, cell keys, sample range, config hash);
        numbers compare to 1e-12 relative.
    stage : str, optional
        Required ``roadest.stage``; also checks the stage's scalar columns and types
        (:data:`SCHEMAS`). Default: the file's own stage.
    series : tuple of str
        ``list<float32>`` columns the file must hold, all series of one length.
    only : bool
        Read just the stage's scalar columns and ``series`` (default: every column).

    Returns
    -------
    Artifact
    """
    # One open of the file for its metadata and columns. ParquetFile.read, not
    # pq.read_table: the latter goes through pyarrow.dataset, whose import costs a job more
    # CPU (about 0.5 s here) than reading a 50 MB artifact.
    try:
        with pq.ParquetFile(path) as pf:
            meta = _decode_meta(pf.schema_arrow, path)
            if meta["format"] != FORMAT:
                raise ValueError(
                    f"{path}: artifact format {meta['format']}, this code reads format {FORMAT}"
                )
            if stage is not None and meta["stage"] != stage:
                raise ValueError(
                    f"{path}: expected a {stage!r} artifact, the file is a {meta['stage']!r}"
                    " artifact"
                )
            schema = SCHEMAS.get(meta["stage"], {})
            names = pf.schema_arrow.names
            table = pf.read(
                columns=[c for c in names if c in schema or c in series] if only else None
            )
    except (OSError, pa.ArrowException) as exc:
        raise ValueError(f"{path}: not a readable Parquet file ({exc})") from None
    for name, typ in schema.items():
        if name not in table.column_names:
            raise ValueError(f"{path}: missing column {name!r} of a {meta['stage']!r} artifact")
        if not table.schema.field(name).type.equals(typ):
            raise ValueError(
                f"{path}: column {name!r} has type {table.schema.field(name).type}, expected {typ}"
            )
    for name in series:
        if name not in table.column_names:
            raise ValueError(f"{path}: missing series column {name!r}")
        if not table.schema.field(name).type.equals(SERIES_TYPE):
            raise ValueError(
                f"{path}: column {name!r} has type {table.schema.field(name).type}, expected {SERIES_TYPE}"
            )
        _series_layout(table, name, path)
    if table.num_rows != meta.get("rows"):
        raise ValueError(
            f"{path}: holds {table.num_rows} rows, its metadata says {meta.get('rows')}"
        )
    if expect_rows is not None and table.num_rows != int(expect_rows):
        raise ValueError(f"{path}: holds {table.num_rows} rows, expected {int(expect_rows)}")
    for key, want in (expect_meta or {}).items():
        if key not in meta:
            raise ValueError(f"{path}: metadata lacks {key!r} (expected {want!r})")
        if not _same(meta[key], want):
            raise ValueError(
                f"{path}: metadata {key!r} is {meta[key]!r}, expected {want!r} (stale or foreign file)"
            )
    return Artifact(path, table, meta)
