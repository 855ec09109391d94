"""The survey's config: drives (paths or globs of logger exports), cars and their calibrations,
the network; checked by a JSON schema, then on disk, before any job runs (docs/survey.md)."""

from __future__ import annotations

import dataclasses
import glob
import re
from pathlib import Path

SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "roadest survey config",
    "type": "object",
    "additionalProperties": False,
    "required": ["drives"],
    "properties": {
        "drives": {
            "type": "array",
            "minItems": 1,
            "items": {
                "type": "object",
                "additionalProperties": False,
                "required": ["path"],
                "properties": {
                    "path": {"type": "string", "minLength": 1},
                    "car": {"type": "string", "minLength": 1},
                },
            },
        },
        "cars": {
            "type": "object",
            "additionalProperties": {
                "type": "object",
                "additionalProperties": False,
                "properties": {"calibration": {"type": ["string", "null"]}},
            },
        },
        "network": {"type": ["string", "null"]},
        "output": {"type": "string", "minLength": 1},
        "section_m": {"type": "number", "exclusiveMinimum": 0, "maximum": 10000},
        "tolerance_m": {"type": "number", "exclusiveMinimum": 0, "maximum": 100},
        "segment_m": {"type": "number", "exclusiveMinimum": 0, "maximum": 10000},
        "min_coverage": {"type": "number", "minimum": 0, "maximum": 1},
    },
}
"""The config's JSON schema (draft 2020-12)."""

NOMINAL = "nominal"
"""The car of a drive that names none: the nominal car, uncalibrated."""
DEFAULTS = {
    "network": None,
    "output": "survey",
    "section_m": 100.0,
    "tolerance_m": 15.0,
    "segment_m": 100.0,
    "min_coverage": 0.5,
}
"""Defaults of the optional keys (``output`` relative to the config file's folder)."""
DRIVE_ID = re.compile(r"[^A-Za-z0-9_.-]+")


class SurveyError(ValueError):
    """A survey config that cannot run: every problem found, one per line."""


@dataclasses.dataclass(frozen=True)
class Drive:
    """One drive: ``id`` (its file's stem), ``path`` (absolute), ``car``, and ``calibration``
    (the car's calibration file, absolute, or None: uncalibrated)."""

    id: str
    path: str
    car: str
    calibration: str | None


@dataclasses.dataclass(frozen=True)
class Survey:
    """A checked survey config: the drives, the network file (absolute, or None: built from
    the drives' tracks), the output folder (absolute) and the settings."""

    drives: tuple[Drive, ...]
    network: str | None
    output: str
    section_m: float
    tolerance_m: float
    segment_m: float
    min_coverage: float

    def drive(self, drive_id: str) -> Drive:
        """The drive named ``drive_id`` (``KeyError`` if none)."""
        return {d.id: d for d in self.drives}[drive_id]


def check_schema(config: dict) -> None:
    """Raise :class:`SurveyError` naming every place ``config`` breaks :data:`SCHEMA`."""
    import jsonschema

    v = jsonschema.Draft202012Validator(SCHEMA)
    errors = sorted(v.iter_errors(config), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"{'/'.join(map(str, e.absolute_path)) or '(top)'}: {e.message}" for e in errors]
        raise SurveyError("survey config:\n  " + "\n  ".join(lines))


def _resolve(base: Path, path: str) -> Path:
    p = Path(path).expanduser()
    return p if p.is_absolute() else base / p


def _drive_id(path: Path) -> str:
    name = path.name
    for suffix in (".zip", ".csv", ".parquet", ".txt"):
        if name.lower().endswith(suffix):
            name = name[: -len(suffix)]
    return DRIVE_ID.sub("_", name)


def load(config: dict, base: str | Path = ".", *, check_files: bool = True) -> Survey:
    """Check a survey config and resolve its paths (relative ones against ``base``).

    Parameters
    ----------
    config : dict
        The parsed config (YAML or JSON).
    base : path-like
        The folder relative paths start from (the config file's).
    check_files : bool
        Also read every drive's export and the network (see :func:`check_inputs`).

    Returns
    -------
    Survey

    Raises
    ------
    SurveyError
        Every problem found: the schema, a path or glob matching nothing, two drives with one
        id, a car with a calibration file that does not exist, an unreadable drive, a network
        that is not LineStrings with ids.
    """
    check_schema(config)
    base = Path(base).resolve()
    cfg = {**DEFAULTS, **config}
    cars = cfg.get("cars") or {}
    problems, drives, seen = [], [], {}
    for i, entry in enumerate(cfg["drives"]):
        car = entry.get("car", NOMINAL)
        if car != NOMINAL and car not in cars:
            problems.append(
                f"drives/{i}: car {car!r} is not among cars ({', '.join(cars) or 'none'})"
            )
            continue
        calib = (cars.get(car) or {}).get("calibration")
        calib_path = None
        if calib is not None:
            calib_path = _resolve(base, calib)
            if not calib_path.is_file():
                problems.append(f"cars/{car}/calibration: {calib} does not exist")
        pattern = str(_resolve(base, entry["path"]))
        paths = sorted(glob.glob(pattern)) if glob.has_magic(pattern) else [pattern]
        if not paths or not Path(paths[0]).exists():
            problems.append(f"drives/{i}: {entry['path']} matches no file or folder")
            continue
        for p in map(Path, paths):
            did = _drive_id(p)
            if did in seen:
                problems.append(f"drives/{i}: {p} has the id {did!r} of {seen[did]}")
                continue
            seen[did] = str(p)
            drives.append(
                Drive(
                    did,
                    str(p.resolve()),
                    car,
                    None if calib_path is None else str(calib_path.resolve()),
                )
            )
    network = None if cfg["network"] is None else str(_resolve(base, cfg["network"]).resolve())
    survey = Survey(
        tuple(drives), network, str(_resolve(base, cfg["output"]).resolve()),
        float(cfg["section_m"]), float(cfg["tolerance_m"]), float(cfg["segment_m"]),
        float(cfg["min_coverage"]),
    )  # fmt: skip
    if check_files and not problems:
        problems += check_inputs(survey)
    if problems:
        raise SurveyError("survey config:\n  " + "\n  ".join(problems))
    return survey


def check_inputs(survey: Survey) -> list[str]:
    """The problems with the survey's files: a drive the logger readers cannot read (or
    without positions), a calibration file that is not ``roadest calibrate``'s, a network that
    is not LineStrings with ids. Empty when all can be used."""
    from .. import geo
    from .estimate import read_calibration, read_drive_table

    problems = []
    for d in survey.drives:
        try:
            df = read_drive_table(d.path)
        except (OSError, ValueError) as exc:
            problems.append(f"drive {d.id} ({d.path}): {str(exc).splitlines()[0]}")
            continue
        if "lat" not in df.columns or "lon" not in df.columns:
            problems.append(f"drive {d.id} ({d.path}): no positions (lat, lon): cannot be matched")
    for path in sorted({d.calibration for d in survey.drives if d.calibration}):
        try:
            read_calibration(path)
        except (OSError, ValueError) as exc:
            problems.append(f"calibration {path}: {str(exc).splitlines()[0]}")
    if survey.network is not None:
        try:
            geo.read_network(survey.network)
        except geo.NetworkError as exc:
            problems.append(str(exc))
    return problems


def read(path: str | Path, *, check_files: bool = True) -> Survey:
    """Read a survey config file (YAML or JSON) and :func:`load` it against its folder."""
    import yaml

    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise SurveyError(f"cannot read survey config {path}: {exc}") from None
    if not isinstance(data, dict):
        raise SurveyError(f"survey config {path} must be a mapping with a 'drives' list")
    return load(data, p.resolve().parent, check_files=check_files)
