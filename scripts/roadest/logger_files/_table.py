"""Text tables as loggers write them: delimiter, decimal mark, headers with units, time units.

Every problem raises :class:`RecordingError` (a ``ValueError``) with one line saying what is
wrong and what to do.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import re

import numpy as np

from ..conditioning import RATE_RANGE_HZ  # the time unit is the one that puts the median step here

DELIMITERS = {",": "comma", ";": "semicolon", "\t": "tab"}
"""Field delimiters recognised, with their names."""
DECIMALS = (".", ",")
"""Decimal marks recognised."""
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9}
"""Time units and their length in seconds (``us`` and ``µs`` are the same)."""
EPOCH_RANGE_S = (1e8, 1e10)
"""A first time in this range (1973 to 2286 in seconds since 1970) is an epoch time stamp."""
SNIFF_LINES = 20
"""Lines looked at to find the delimiter and the decimal mark."""


class RecordingError(ValueError):
    """A recording that cannot be read: one line saying what is wrong and what to do."""


@dataclasses.dataclass(frozen=True)
class Dialect:
    """How a text table was written.

    Attributes
    ----------
    delimiter : str
        Field delimiter (``,``, ``;`` or a tab).
    decimal : str
        Decimal mark (``.`` or ``,``).
    how : str
        How the two were decided (``"stated"`` or ``"detected"``).
    """

    delimiter: str
    decimal: str
    how: str


def decode(raw: bytes, name: str) -> str:
    """The text of a file: UTF-8 (with or without a byte-order mark), else Latin-1.

    Raises
    ------
    RecordingError
        An empty file, or one that holds binary data (a NUL byte in its first 4 kB).
    """
    if not raw.strip():
        raise RecordingError(f"{name} is empty: export the recording again")
    if b"\x00" in raw[:4096]:
        raise RecordingError(
            f"{name} is not a CSV text file (it holds binary data): export the recording as CSV"
        )
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _split(line: str, delimiter: str) -> list[str]:
    return next(iter(csv.reader([line], delimiter=delimiter)), [])


def sniff(
    text: str, name: str, delimiter: str | None = None, decimal: str | None = None
) -> Dialect:
    """Find the delimiter and decimal mark of a table from its first :data:`SNIFF_LINES` lines.

    The delimiter is the candidate (``,``, ``;``, tab) that splits the header and every data
    line looked at into the same number (> 1) of fields, the most fields winning; the decimal
    mark is ``,`` when the delimiter is not a comma and a data field reads as
    ``digits,digits``, else ``.``.

    Parameters
    ----------
    text : str
        The file's text.
    name : str
        How messages name the file.
    delimiter, decimal : str, optional
        Stated by the user; checked, not detected.

    Returns
    -------
    Dialect
    """
    lines = [ln for ln in text.splitlines()[:SNIFF_LINES] if ln.strip()]
    for value, allowed, what in (
        (delimiter, DELIMITERS, "delimiter"),
        (decimal, DECIMALS, "decimal"),
    ):
        if value is not None and value not in allowed:
            shown = ", ".join(repr(a) for a in allowed)
            raise RecordingError(f"{what} must be one of {shown}, got {value!r}")
    stated = delimiter is not None
    if delimiter is None:
        best = 0
        for cand in DELIMITERS:
            counts = {len(_split(ln, cand)) for ln in lines}
            if len(counts) == 1 and (n := counts.pop()) > max(best, 1):
                delimiter, best = cand, n
        if delimiter is None:
            raise RecordingError(
                f"{name} is not a table of comma-, semicolon- or tab-separated columns with one "
                "header line (the first lines split into different numbers of fields); export it "
                "as CSV or state the delimiter"
            )
    if decimal is None:
        comma_number = re.compile(r"^\s*[-+]?\d+,\d+([eE][-+]?\d+)?\s*$")
        fields = [f for ln in lines[1:] for f in _split(ln, delimiter)]
        decimal = "," if delimiter != "," and any(comma_number.match(f) for f in fields) else "."
    elif decimal == delimiter:
        raise RecordingError(
            f"{name}: the decimal mark and the delimiter cannot both be {decimal!r}"
        )
    return Dialect(delimiter, decimal, "stated" if stated else "detected")


def read_table(text: str, name: str, dialect: Dialect):
    """Parse a table's text into a :class:`pandas.DataFrame` (header row first)."""
    import pandas as pd

    try:
        df = pd.read_csv(
            io.StringIO(text), sep=dialect.delimiter, decimal=dialect.decimal, skipinitialspace=True
        )
    except Exception as exc:  # pandas raises several types for malformed text
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RecordingError(f"cannot read {name} as CSV: {first}") from None
    if df.empty:
        raise RecordingError(f"{name} has a header but no data rows: export the recording again")
    return df


_UNIT = re.compile(r"^(?P<name>.*?)\s*[\(\[](?P<unit>[^\)\]]*)[\)\]]\s*$")
_SUFFIX_UNITS = ("ms", "us", "ns", "s", "kmh", "mps", "g")


def split_header(header: str) -> tuple[str, str | None]:
    """A column header as ``(name, unit)``: lower case, the unit from ``name (unit)``,
    ``name [unit]`` or a ``name_unit`` suffix of a known unit, e.g. ``"Time (s)"`` ->
    ``("time", "s")``, ``"AX (m/s^2)"`` -> ``("ax", "m/s^2")``, ``"time_ms"`` ->
    ``("time", "ms")``."""
    h = str(header).strip().strip('"').strip()
    m = _UNIT.match(h)
    if m:
        return m.group("name").strip().lower(), m.group("unit").strip().replace("²", "^2")
    low = h.lower()
    for u in _SUFFIX_UNITS:
        if low.endswith("_" + u) and len(low) > len(u) + 1:
            return low[: -len(u) - 1], u
    return low, None


@dataclasses.dataclass(frozen=True)
class TimeUnit:
    """The unit of a time column and how it was decided.

    Attributes
    ----------
    unit : str
        One of :data:`TIME_UNITS`.
    how : str
        ``"stated"``, ``"header"`` or ``"median step"`` (the one unit giving 40 Hz to 2 kHz).
    epoch : bool
        The first time is an epoch time stamp (seconds since 1970 in :data:`EPOCH_RANGE_S`).
    start : float
        The first recorded time in that unit (the times returned start from 0).
    """

    unit: str
    how: str
    epoch: bool
    start: float


def _unit_from_step(step: float, name: str) -> str:
    lo, hi = RATE_RANGE_HZ
    tol = 1e-6  # a step rounded in the file may put the rate a hair outside
    rates = {u: 1.0 / (step * f) for u, f in TIME_UNITS.items() if u != "µs"}
    fits = [u for u, r in rates.items() if lo * (1 - tol) <= r <= hi * (1 + tol)]
    if len(fits) != 1:
        raise RecordingError(
            f"{name}: cannot tell the time unit: the median step {step:g} gives no rate of "
            f"{lo:g} Hz to {hi / 1000:g} kHz in s, ms, us or ns; state it (time_unit='s', 'ms', 'us' "
            "or 'ns')"
        )
    return fits[0]


def time_seconds(
    values, name: str, *, stated: str | None = None, header_unit: str | None = None
) -> tuple[np.ndarray, TimeUnit]:
    """Times in seconds from the first sample, with the unit decided (stated, header, step).

    Integer time stamps (epoch nanoseconds) are made relative in integers before conversion,
    so no precision is lost. Non-numeric or missing times and time that goes backwards are
    errors naming the row (counting data rows from 0, the header not counted).

    Parameters
    ----------
    values : array_like
        The recorded times.
    name : str
        How messages name the file.
    stated : str, optional
        The unit given by the user (one of :data:`TIME_UNITS`).
    header_unit : str, optional
        The unit the header names, e.g. ``s`` from ``Time (s)``.

    Returns
    -------
    t : ndarray
        Seconds from the first row.
    TimeUnit
    """
    import pandas as pd

    raw = pd.Series(values)
    num = pd.to_numeric(raw, errors="coerce")
    bad = np.flatnonzero(num.isna().to_numpy())
    if bad.size:
        raise RecordingError(
            f"{name}: time at row {bad[0]} is {raw.iloc[bad[0]]!r}, not a number; fix or cut that row"
        )
    if pd.api.types.is_integer_dtype(num):
        ints = num.to_numpy(dtype=np.int64)
        rel, start = (ints - ints[0]).astype(float), float(ints[0])
    else:
        arr = num.to_numpy(dtype=float)
        rel, start = arr - arr[0], float(arr[0])
    step = np.diff(rel)
    back = np.flatnonzero(step < 0)
    if back.size:
        i = int(back[0])
        raise RecordingError(
            f"{name}: time goes backwards at row {i + 1} ({rel[i + 1] + start:.10g} after "
            f"{rel[i] + start:.10g} at row {i}); sort the rows by time or cut the recording there"
        )
    positive = step[step > 0]
    if positive.size == 0:
        raise RecordingError(
            f"{name}: the time never increases ({raw.size} rows); check the time column"
        )
    if stated is not None:
        if stated not in TIME_UNITS:
            raise RecordingError(
                f"time_unit must be one of {', '.join(TIME_UNITS)}, got {stated!r}"
            )
        unit, how = stated, "stated"
    elif header_unit is not None and header_unit.lower() in TIME_UNITS:
        unit, how = header_unit.lower(), "header"
    else:
        unit, how = _unit_from_step(float(np.median(positive)), name), "median step"
    factor = TIME_UNITS[unit]
    epoch = EPOCH_RANGE_S[0] <= start * factor <= EPOCH_RANGE_S[1]
    return rel * factor, TimeUnit("us" if unit == "µs" else unit, how, bool(epoch), start)


def merge_repeated(t: np.ndarray, columns: dict[str, np.ndarray]) -> tuple[np.ndarray, dict, int]:
    """Merge rows that repeat the previous row's time: the mean of their values.

    Parameters
    ----------
    t : ndarray
        Non-decreasing times, s.
    columns : dict
        Name -> values (float arrays of ``t``'s length; NaN ignored in the mean).

    Returns
    -------
    t : ndarray
        Strictly increasing times.
    columns : dict
        The merged values.
    merged : int
        Rows removed (``len(t_in) - len(t_out)``).
    """
    new = np.ones(t.size, dtype=bool)
    new[1:] = np.diff(t) > 0
    merged = int(t.size - np.count_nonzero(new))
    if merged == 0:
        return t, columns, 0
    group = np.cumsum(new) - 1
    out = {}
    for k, v in columns.items():
        v = np.asarray(v, dtype=float)
        ok = np.isfinite(v)
        s = np.bincount(group, weights=np.where(ok, v, 0.0))
        c = np.bincount(group, weights=ok.astype(float))
        with np.errstate(invalid="ignore", divide="ignore"):
            out[k] = np.where(c > 0, s / np.maximum(c, 1), np.nan)
    return t[new], out, merged
