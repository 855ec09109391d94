"""Reading what phone loggers write: phyphox, Sensor Logger, plain CSV; one table for roadest.

docs/modules.md (roadest.logger_files) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import dataclasses
import math
import zipfile
from pathlib import Path

import numpy as np

from ._fixes import MAX_ACCURACY_M, FixReport, clean_fixes, on_time_base
from ._table import (
    DELIMITERS,
    TIME_UNITS,
    Dialect,
    RecordingError,
    TimeUnit,
    decode,
    merge_repeated,
    read_table,
    sniff,
    split_header,
    time_seconds,
)
from ._vertical import TILT_WINDOW_S, Vertical, gravity_vertical, stated_vertical

G = 9.80665
"""Standard gravity, m/s^2 (accelerations in g are multiplied by it)."""
ACCEL_UNITS = {None: 1.0, "m/s^2": 1.0, "m/s2": 1.0, "ms^-2": 1.0, "m s^-2": 1.0, "g": G}
SPEED_UNITS = {None: 1.0, "m/s": 1.0, "mps": 1.0, "km/h": 1 / 3.6, "kmh": 1 / 3.6, "mph": 0.44704}
TIME_NAMES = ("time", "t", "timestamp", "seconds_elapsed")
ROADEST = ("a1", "a2", "deflection")
PHYPHOX_FILES = ("accelerometer.csv", "linear acceleration.csv", "linear accelerometer.csv")


@dataclasses.dataclass(frozen=True)
class ReadReport:
    """What :func:`read_recording` read and how (see the module docstring for the rules).

    Attributes
    ----------
    path, format : str
        The path given; ``"phyphox"``, ``"sensor logger"``, ``"plain 3-axis"``, ``"roadest"``.
    files : tuple of str
        Files read (names inside the folder or zip).
    acceleration : str
        ``"with gravity"`` or ``"without gravity"``; ``accel_unit`` ``"m/s^2"`` or ``"g"``.
    delimiter, decimal, dialect_how : str
        Of the acceleration file (``"stated"``, ``"detected"``, or ``"parquet"``).
    time_unit, time_unit_how : str
        The unit and how it was decided (``"stated"``, ``"header"``, ``"median step"``,
        ``"format"``); ``epoch``: the times were epoch time stamps.
    rows_read, rows : int
        Acceleration rows in the file, and in the table returned.
    rate_hz, duration_s : float
        ``1 / median step`` and the time covered.
    repeated_times_merged : int
        Acceleration rows merged because they repeated a time.
    columns : tuple of (str, str)
        Header as written -> the column or axis it became.
    vertical : Vertical or None
        How ``a1`` was found from three axes.
    fixes : FixReport or None
        Position fixes read, dropped and kept.
    speed_source : str
        Where the speed comes from.
    notes : tuple of str
        Anything else worth saying.
    """

    path: str
    format: str
    files: tuple
    acceleration: str
    accel_unit: str
    delimiter: str
    decimal: str
    dialect_how: str
    time_unit: str
    time_unit_how: str
    epoch: bool
    rows_read: int
    rows: int
    rate_hz: float
    duration_s: float
    repeated_times_merged: int
    columns: tuple
    vertical: Vertical | None
    fixes: FixReport | None
    speed_source: str
    notes: tuple = ()

    def as_dict(self) -> dict:
        """A JSON-ready dict (NaN as None, tuples as lists)."""

        def clean(v):
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            return v

        return clean(dataclasses.asdict(self))

    def lines(self) -> list[str]:
        """The report as lines of text for people."""
        dname = DELIMITERS.get(self.delimiter, self.delimiter)
        out = [
            f"read {self.path} ({self.format}): {', '.join(self.files)}",
            f"  {dname}-separated, decimal {'comma' if self.decimal == ',' else 'point'} "
            f"({self.dialect_how}); time in {self.time_unit} ({self.time_unit_how}"
            + (", epoch time stamps made relative" if self.epoch else "")
            + ")",
            f"  {self.rows} rows ({self.rows_read} read, {self.repeated_times_merged} repeating a "
            f"time merged), {self.rate_hz:.4g} Hz over {self.duration_s:.1f} s",
            f"  acceleration {self.acceleration}, in {self.accel_unit}",
        ]
        v = self.vertical
        if v is not None:
            gx, gy, gz = v.gravity
            out.append(
                f"  vertical: {v.method}; mean gravity ({gx:.3f}, {gy:.3f}, {gz:.3f}) m/s^2, "
                f"|g| {v.magnitude:.3f}; tilt {v.tilt_deg:.1f} deg from flat, drift up to "
                f"{v.drift_deg:.1f} deg ({v.window_s:g} s window)"
            )
        f = self.fixes
        if f is not None:
            out.append(
                f"  fixes: {f.read} read, {f.kept} kept; left out {f.no_value} without a value, "
                f"{f.poor_accuracy} with horizontal accuracy > {f.max_accuracy_m:g} m; "
                f"{f.repeated_times_merged} repeating a time merged; {f.with_speed} with a speed"
            )
            for t0, apart, covered in f.jumps:
                out.append(
                    f"  note: the position jumps {apart:.0f} m at t = {t0:.1f} s where the GPS "
                    f"speed covers {covered:.0f} m (the phone lost and found its lock): "
                    "sections there may be matched short"
                )
        out.append(f"  speed: {self.speed_source}")
        out += [f"  note: {n}" for n in self.notes]
        return out


# ----------------------------------------------------------------------------- sources


def _members(path: Path) -> dict[str, tuple[str, object]]:
    """Files of a folder or zip: lower-case base name -> (name shown, a loader of bytes)."""
    out: dict[str, tuple[str, object]] = {}
    if path.is_dir():
        for p in sorted(path.iterdir()):
            if p.is_file():
                out.setdefault(p.name.lower(), (p.name, p.read_bytes))
        return out
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise RecordingError(
            f"{path} is not a readable zip file ({exc}); export it again"
        ) from None
    for info in sorted(zf.infolist(), key=lambda i: (i.filename.count("/"), i.filename)):
        name = info.filename.rsplit("/", 1)[-1]
        if info.is_dir() or not name or info.filename.startswith("__MACOSX"):
            continue
        out.setdefault(name.lower(), (info.filename, lambda n=info.filename: zf.read(n)))
    return out


@dataclasses.dataclass(frozen=True)
class _Table:
    """One parsed CSV: its frame, header split into (name, unit), dialect, name shown."""

    df: object
    heads: dict
    dialect: Dialect
    name: str


def _parse(raw: bytes, name: str, delimiter=None, decimal=None) -> _Table:
    text = decode(raw, name)
    dialect = sniff(text, name, delimiter, decimal)
    df = read_table(text, name, dialect)
    return _Table(df, {c: split_header(c) for c in df.columns}, dialect, name)


def _find(table: _Table, names, *, required: str | None = None):
    """The first column whose name (units stripped) is one of ``names``: (header, unit)."""
    for want in names:
        for col, (n, unit) in table.heads.items():
            if n == want:
                return col, unit
    if required:
        cols = ", ".join(str(c) for c in table.df.columns)
        raise RecordingError(f"{table.name} has no {required} column; columns: {cols}")
    return None, None


def _values(table: _Table, col) -> np.ndarray:
    import pandas as pd

    v = pd.to_numeric(table.df[col], errors="coerce")
    bad = np.flatnonzero(v.isna().to_numpy() & table.df[col].notna().to_numpy())
    if bad.size:
        raise RecordingError(
            f"{table.name}: column {col!r} is not numeric at row {bad[0]} "
            f"({table.df[col].iloc[bad[0]]!r}); fix the value or state the decimal mark"
        )
    return v.to_numpy(dtype=float)


_AXIS_PREFIXES = ("", "a", "acc", "accel", "acceleration", "linear acceleration", "gf")


def _axis(name: str) -> str | None:
    """``x``, ``y`` or ``z`` when a header names an acceleration axis, e.g. ``"x"``,
    ``"ax"``, ``"acc_x"``, ``"acceleration x"``, ``"linear acceleration x"``, ``"gfx"``."""
    for sep in ("", " ", "_"):
        for prefix in _AXIS_PREFIXES:
            for axis in "xyz":
                if name == f"{prefix}{sep if prefix else ''}{axis}":
                    return axis
    return None


def _axes(table: _Table) -> tuple[np.ndarray, str, list] | None:
    """The three acceleration axes in m/s^2 (shape (n, 3)), their unit and the column map."""
    found = {}
    for col, (name, unit) in table.heads.items():
        axis = _axis(name)
        if axis and axis not in found:
            found[axis] = (col, unit, name)
    if not found:
        return None
    if len(found) < 3:
        missing = ", ".join(a for a in "xyz" if a not in found)
        raise RecordingError(
            f"{table.name} has acceleration axes {', '.join(sorted(found))} but not {missing}; "
            "three axes are needed to find the vertical (or give a1)"
        )
    units = set()
    cols = []
    for axis in "xyz":
        col, unit, name = found[axis]
        unit = "g" if name.startswith("gf") and unit is None else unit
        key = None if unit is None else unit.lower().replace(" ", "")
        key = "m/s^2" if key in ("m/s^2", "m/s2", "ms^-2", "ms-2", "m*s^-2") else key
        if key not in ACCEL_UNITS:
            raise RecordingError(
                f"{table.name}: column {col!r} has the unit {unit!r}; accelerations must be in "
                "m/s^2 or g"
            )
        units.add(key)
        cols.append((str(col), f"axis {axis}"))
    if len(units) > 1:
        raise RecordingError(f"{table.name}: the three axes are in different units ({units})")
    unit = units.pop()
    xyz = np.stack([_values(table, found[a][0]) for a in "xyz"], axis=1) * ACCEL_UNITS[unit]
    return xyz, ("g" if unit == "g" else "m/s^2"), cols


def _time(table: _Table, time_unit, *, names=TIME_NAMES) -> tuple[np.ndarray, TimeUnit, str]:
    col, unit = _find(table, names, required="time (" + ", ".join(names) + ")")
    t, tu = time_seconds(table.df[col].to_numpy(), table.name, stated=time_unit, header_unit=unit)
    return t, tu, str(col)


def _merged_frame(t, columns: dict):
    """The table roadest takes, after merging repeated times: (frame, rows merged)."""
    import pandas as pd

    t, columns, merged = merge_repeated(t, columns)
    return pd.DataFrame({"time": t, **columns}), merged


def _vertical(xyz, t, opts, gravity=None) -> tuple[np.ndarray, Vertical]:
    if opts["vertical"] is not None:
        return stated_vertical(xyz, opts["vertical"])
    step = np.diff(t)
    dt = float(np.median(step[step > 0]))
    return gravity_vertical(
        xyz, dt, window_s=opts["tilt_window_s"], gravity=gravity, follow=opts["follow_tilt"]
    )


def _report(path, fmt, files, table: _Table, tu: TimeUnit, df, merged, **kw) -> ReadReport:
    t = df["time"].to_numpy()
    step = np.diff(t)
    return ReadReport(
        path=str(path),
        format=fmt,
        files=tuple(files),
        delimiter=table.dialect.delimiter,
        decimal=table.dialect.decimal,
        dialect_how=table.dialect.how,
        time_unit=tu.unit,
        time_unit_how=kw.pop("time_unit_how", tu.how),
        epoch=tu.epoch,
        rows_read=int(len(table.df)),
        rows=int(len(df)),
        rate_hz=float(1.0 / np.median(step)) if step.size else float("nan"),
        duration_s=float(t[-1] - t[0]),
        repeated_times_merged=int(merged),
        **kw,
    )


# ----------------------------------------------------------------------------- formats


def _location(members, name_map, acc: TimeUnit, opts, time_names=TIME_NAMES):
    """Fixes of a logger's location file on the acceleration's clock: (fixes, report, file)."""
    if "location.csv" not in members:
        return None, None, None
    shown, load = members["location.csv"]
    table = _parse(load(), shown, opts["delimiter"], opts["decimal"])
    col, _ = _find(table, time_names, required="time")
    t, tu = time_seconds(table.df[col].to_numpy(), shown, stated=acc.unit)
    t = t + (tu.start - acc.start) * TIME_UNITS[acc.unit]
    got = {}
    for key, names in name_map.items():
        c, _ = _find(table, names, required=key if key in ("lat", "lon") else None)
        got[key] = None if c is None else _values(table, c)
    fixes, report = clean_fixes(
        t, got["lat"], got["lon"], got.get("speed"), got.get("accuracy"), opts["max_accuracy_m"]
    )
    return fixes, report, shown


def _with_positions(df, fixes):
    """Add lat, lon (and speed when usable) on the table's times; the speed source."""
    if fixes is None:
        return df, "none in the export (give a constant speed)"
    cols, source = on_time_base(df["time"].to_numpy(), fixes)
    for k, v in cols.items():
        df[k] = v
    return df, source


_PHYPHOX_LOCATION = {
    "lat": ("latitude", "lat"),
    "lon": ("longitude", "lon"),
    "speed": ("velocity", "speed"),
    "accuracy": ("horizontal accuracy",),
}
_SENSOR_LOGGER_LOCATION = {
    "lat": ("latitude",),
    "lon": ("longitude",),
    "speed": ("speed",),
    "accuracy": ("horizontalaccuracy",),
}


def _read_phyphox(path, members, opts):
    key = next(k for k in PHYPHOX_FILES if k in members)
    shown, load = members[key]
    table = _parse(load(), shown, opts["delimiter"], opts["decimal"])
    t, tu, tcol = _time(table, opts["time_unit"])
    axes = _axes(table)
    if axes is None:
        raise RecordingError(
            f"{shown} has no X, Y, Z acceleration columns; columns: {list(table.df.columns)}"
        )
    xyz, unit, cols = axes
    t, merged_cols, merged = merge_repeated(t, {a: xyz[:, i] for i, a in enumerate("xyz")})
    xyz = np.stack([merged_cols[a] for a in "xyz"], axis=1)
    a1, vertical = _vertical(xyz, t, opts)
    df, _ = _merged_frame(t, {"a1": a1})
    fixes, fix_report, loc_name = _location(members, _PHYPHOX_LOCATION, tu, opts)
    df, source = _with_positions(df, fixes)
    report = _report(
        path,
        "phyphox",
        [shown] + ([loc_name] if loc_name else []),
        table,
        tu,
        df,
        merged,
        acceleration="with gravity" if key == "accelerometer.csv" else "without gravity",
        accel_unit=unit,
        columns=tuple([(tcol, "time")] + cols),
        vertical=vertical,
        fixes=fix_report,
        speed_source=source,
    )
    return df, report


def _read_sensor_logger(path, members, opts):
    key = "totalacceleration.csv" if "totalacceleration.csv" in members else "accelerometer.csv"
    if key not in members:
        raise RecordingError(
            f"{path}: a Sensor Logger export needs TotalAcceleration.csv or Accelerometer.csv; "
            f"files: {', '.join(v[0] for v in members.values())}"
        )
    shown, load = members[key]
    table = _parse(load(), shown, opts["delimiter"], opts["decimal"])
    stated = opts["time_unit"] or "ns"
    t, tu, tcol = _time(table, stated, names=("time",))
    xyz, unit, cols = _axes(table) or (None, None, None)
    if xyz is None:
        raise RecordingError(f"{shown} has no x, y, z columns; columns: {list(table.df.columns)}")
    t, merged_cols, merged = merge_repeated(t, {a: xyz[:, i] for i, a in enumerate("xyz")})
    xyz = np.stack([merged_cols[a] for a in "xyz"], axis=1)
    files, gravity = [shown], None
    if key == "accelerometer.csv" and "gravity.csv" in members and opts["vertical"] is None:
        gshown, gload = members["gravity.csv"]
        gtable = _parse(gload(), gshown, opts["delimiter"], opts["decimal"])
        gt, gtu = time_seconds(gtable.df["time"].to_numpy(), gshown, stated=tu.unit)
        gt = gt + (gtu.start - tu.start) * TIME_UNITS[tu.unit]
        gxyz = _axes(gtable)[0]
        gravity = np.stack([np.interp(t, gt, gxyz[:, i]) for i in range(3)], axis=1)
        files.append(gshown)
    a1, vertical = _vertical(xyz, t, opts, gravity=gravity)
    df, _ = _merged_frame(t, {"a1": a1})
    fixes, fix_report, loc_name = _location(members, _SENSOR_LOGGER_LOCATION, tu, opts, ("time",))
    df, source = _with_positions(df, fixes)
    report = _report(
        path,
        "sensor logger",
        files + ([loc_name] if loc_name else []),
        table,
        tu,
        df,
        merged,
        time_unit_how="stated" if opts["time_unit"] else "format (epoch ns, as documented)",
        acceleration="with gravity" if key == "totalacceleration.csv" else "without gravity",
        accel_unit=unit,
        columns=tuple([(tcol, "time")] + cols),
        vertical=vertical,
        fixes=fix_report,
        speed_source=source,
    )
    return df, report


def _plain_columns(table: _Table) -> tuple[dict, list]:
    """roadest's own columns of a plain table, converted to its units: (columns, header map)."""
    out, cols = {}, []
    for col, (name, unit) in table.heads.items():
        key = unit.lower().replace(" ", "") if unit else None
        if name in ("a1", "a2"):
            factor = ACCEL_UNITS.get("m/s^2" if key in ("m/s^2", "m/s2", "ms^-2") else key)
            target = name
        elif name == "deflection":
            factor, target = {None: 1.0, "m": 1.0, "mm": 1e-3}.get(key), name
        elif name in ("speed", "velocity", "v"):
            factor, target = SPEED_UNITS.get(key), "speed"
        elif name in ("lat", "latitude", "lon", "longitude", "lng"):
            factor, target = (1.0 if key in (None, "°", "deg", "degrees") else None), name[:3]
            target = "lon" if target == "lng" else target
        else:
            continue
        if factor is None:
            raise RecordingError(f"{table.name}: column {col!r} has an unknown unit {unit!r}")
        if target in out:
            raise RecordingError(f"{table.name}: two columns give {target}; keep one")
        out[target] = _values(table, col) * factor
        cols.append((str(col), target))
    return out, cols


def _read_plain(path, table: _Table, opts):
    t, tu, tcol = _time(table, opts["time_unit"])
    columns, cols = _plain_columns(table)
    vertical, fmt, acceleration, unit = None, "roadest", "as given (a1)", "m/s^2"
    if "a1" not in columns:
        axes = _axes(table)
        if axes is None:
            raise RecordingError(
                f"{table.name} has no acceleration: give a1 (m/s^2) or three axes ax, ay, az; "
                f"columns: {', '.join(str(c) for c in table.df.columns)}"
            )
        xyz, unit, axis_cols = axes
        cols += axis_cols
        t, merged_cols, _ = merge_repeated(t, {a: xyz[:, i] for i, a in enumerate("xyz")})
        xyz = np.stack([merged_cols[a] for a in "xyz"], axis=1)
        a1, vertical = _vertical(xyz, t, opts)
        t_full = time_seconds(table.df[tcol].to_numpy(), table.name, stated=tu.unit)[0]
        _, columns, _ = merge_repeated(t_full, columns)
        columns["a1"] = a1
        fmt, acceleration = "plain 3-axis", "from three axes"
    df, merged = _merged_frame(t, columns) if vertical is None else _frame_of(t, columns, table)
    source = "column speed" if "speed" in df else "positions" if "lat" in df else "none in the file"
    report = _report(
        path,
        fmt,
        [table.name],
        table,
        tu,
        df,
        merged,
        acceleration=acceleration,
        accel_unit=unit,
        columns=tuple([(tcol, "time")] + cols),
        vertical=vertical,
        fixes=None,
        speed_source=source,
    )
    return df, report


def _frame_of(t, columns, table):
    import pandas as pd

    return pd.DataFrame({"time": t, **columns}), int(len(table.df) - t.size)


def _parquet_table(path: Path) -> _Table:
    import pandas as pd

    try:
        df = pd.read_parquet(path)
    except Exception as exc:  # pyarrow raises several types for unreadable files
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RecordingError(f"cannot read {path} as Parquet: {first}") from None
    if df.empty:
        raise RecordingError(f"{path} has no rows: export the recording again")
    return _Table(
        df, {c: split_header(c) for c in df.columns}, Dialect("", "", "parquet"), path.name
    )


def _container_format(path: Path, members: dict) -> str:
    if "totalacceleration.csv" in members or "gravity.csv" in members:
        return "sensor logger"
    if "accelerometer.csv" in members:
        head = members["accelerometer.csv"][1]()[:400].decode("utf-8", "replace").lower()
        return "sensor logger" if "seconds_elapsed" in head else "phyphox"
    if any(k in members for k in PHYPHOX_FILES):
        return "phyphox"
    shown = ", ".join(v[0] for v in members.values()) or "none"
    raise RecordingError(
        f"{path} holds no accelerometer export (files: {shown}): expected phyphox's "
        "Accelerometer.csv or Sensor Logger's TotalAcceleration.csv / Accelerometer.csv"
    )


def read_recording(
    path,
    *,
    time_unit: str | None = None,
    delimiter: str | None = None,
    decimal: str | None = None,
    vertical: str | None = None,
    follow_tilt: bool | None = None,
    tilt_window_s: float = TILT_WINDOW_S,
    max_accuracy_m: float = MAX_ACCURACY_M,
):
    """Read a phone logger's export (or a plain CSV/Parquet) into roadest's table.

    Parameters
    ----------
    path : str or Path
        A phyphox or Sensor Logger export (folder or ``.zip``), or one CSV/Parquet file.
    time_unit : {"s", "ms", "us", "ns"}, optional
        The unit of the time column (default: from the header or the median step).
    delimiter : {",", ";", "\\t"}, optional
        Field delimiter (default: detected).
    decimal : {".", ","}, optional
        Decimal mark (default: detected).
    vertical : str, optional
        The phone axis pointing up (``"z"``, ``"-z"``, ``"x"`` ...) instead of gravity's
        direction (needed for acceleration without gravity and no gravity sensor).
    follow_tilt : bool, optional
        Follow the vertical over time (True) or keep the mean one (False); default: follow
        when it strays more than 25 degrees.
    tilt_window_s : float
        Window of the running-mean vertical, s.
    max_accuracy_m : float
        Fixes with a worse stated horizontal accuracy are left out, m.

    Returns
    -------
    table : pandas.DataFrame
        ``time`` (s from the first row, strictly increasing), ``a1`` (m/s^2) and, when the
        export has them, ``a2``, ``deflection``, ``speed`` (m/s), ``lat``, ``lon``.
    ReadReport

    Raises
    ------
    RecordingError
        One line: a missing, empty, binary or unreadable file; a missing column; time going
        backwards; an undecidable time unit; no vertical.
    """
    p = Path(path)
    if not p.exists():
        raise RecordingError(f"{path} does not exist")
    opts = dict(
        time_unit=time_unit,
        delimiter=delimiter,
        decimal=decimal,
        vertical=vertical,
        follow_tilt=follow_tilt,
        tilt_window_s=float(tilt_window_s),
        max_accuracy_m=float(max_accuracy_m),
    )
    if p.is_dir() or p.suffix.lower() == ".zip":
        members = _members(p)
        fmt = _container_format(p, members)
        reader = _read_sensor_logger if fmt == "sensor logger" else _read_phyphox
        return reader(path, members, opts)
    if p.suffix.lower() in (".parquet", ".pq"):
        return _read_plain(path, _parquet_table(p), opts)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise RecordingError(f"cannot read {path}: {exc.strerror or exc}") from None
    if p.name.lower() in PHYPHOX_FILES:
        return _read_phyphox(path, {p.name.lower(): (p.name, lambda: raw)}, opts)
    return _read_plain(path, _parse(raw, p.name, delimiter, decimal), opts)


__all__ = ["FixReport", "ReadReport", "RecordingError", "Vertical", "read_recording"]
