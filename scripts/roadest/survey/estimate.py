"""Per drive: the estimated profile with positions (stage ``profile``) and its segments (stage
``segments``), each one Parquet artifact written atomically (:func:`roadest.artifact_files.write_artifact`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .. import artifact_files as rio
from .. import conditioning, drive, logger_files, vehicle
from ..segments import Piece, segment_records
from ..stretches import DX_M


def read_drive_table(path: str) -> pd.DataFrame:
    """The table a logger export holds (:func:`roadest.logger_files.read_recording`)."""
    df, _ = logger_files.read_recording(path)
    return df


def read_calibration(path: str | None):
    """``roadest calibrate``'s file: a half-car calibration or an IRI gain; None without one."""
    if path is None:
        return None
    import yaml

    from .. import calibration

    data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    if not isinstance(data, dict):
        raise ValueError(f"{path} must be a mapping written by roadest calibrate")
    if data.get("kind") == "iri_gain":
        return calibration.IriGain.from_dict(data)
    return calibration.Calibration.from_dict(data)


def estimate_profile(path: str, calibration_path: str | None = None) -> tuple[pd.DataFrame, dict]:
    """Estimate the road of one drive: the reported profile with time and positions.

    Parameters
    ----------
    path : str
        A logger export with positions.
    calibration_path : str, optional
        The car's calibration (``roadest calibrate``'s file); None: the nominal car.

    Returns
    -------
    frame : pandas.DataFrame
        One row per grid point of the reported stretches: ``distance_m`` (drive distance),
        ``elevation_m``, ``time_s``, ``lat``, ``lon`` (degrees), ``stretch`` (index),
        ``flagged`` (the estimator flagged the stretch).
    meta : dict
        ``estimator``, ``calibrated``, ``calibration``, ``confined`` (band, cycles/m, per
        stretch), ``dx_m``, ``length_m``, ``duration_s``.
    """
    df, read = logger_files.read_recording(path)
    rec = conditioning.condition(df, label=path)
    if rec.fixes is None:
        raise ValueError(f"{path} has no positions (lat, lon): a survey matches drives by them")
    calib = read_calibration(calibration_path)
    est = drive.default_estimator(rec.sensors)
    report = drive.drive_report(
        rec, est, vehicle.PAPER_CAR, label=path, read=read.as_dict(), calibration=calib,
        calibration_file=calibration_path, **drive.confined_options(est, rec.sensors),
    )  # fmt: skip
    from ..segments import time_at_distance

    parts = []
    for k, e in enumerate(report.estimates):
        x = (e.k0 + np.arange(e.report.start, e.report.stop)) * DX_M
        t = time_at_distance(rec.distance, rec.time, x)
        lat, lon = rec.fixes.at(t)
        parts.append(
            pd.DataFrame(
                {
                    "distance_m": x,
                    "elevation_m": e.elevation[e.report],
                    "time_s": t,
                    "lat": lat,
                    "lon": lon,
                    "stretch": np.full(x.size, k, dtype=np.int32),
                    "flagged": np.full(x.size, drive.is_flagged(e)),
                }
            )
        )
    meta = {
        "estimator": report.estimator,
        "calibrated": calib is not None,
        "calibration": report.calibration,
        "confined": [None if e.confined is None else list(e.confined) for e in report.estimates],
        "dx_m": DX_M,
        "length_m": float(rec.distance[-1]),
        "duration_s": float(rec.time[-1] - rec.time[0]),
    }
    return pd.concat(parts, ignore_index=True), meta


def pieces_of(frame: pd.DataFrame, meta: dict) -> list[Piece]:
    """The profile's stretches as segment :class:`roadest.segments.Piece`."""
    out = []
    for k, g in frame.groupby("stretch", sort=True):
        band = meta["confined"][int(k)]
        out.append(
            Piece(
                float(g["distance_m"].iloc[0]),
                g["elevation_m"].to_numpy(),
                "the estimator flagged this stretch" if bool(g["flagged"].iloc[0]) else None,
                None if band is None else tuple(band),
            )
        )
    return out


def segments_table(frame: pd.DataFrame, meta: dict, segment_m: float) -> pd.DataFrame:
    """The drive's fixed-length segments (:func:`roadest.segments.segment_records`) with the
    positions of their ends and their mean speed."""
    records = segment_records(pieces_of(frame, meta), meta["dx_m"], segment_m)
    seg = pd.DataFrame.from_records(records)
    x, t = frame["distance_m"].to_numpy(), frame["time_s"].to_numpy()
    for end in ("start", "end"):
        at = seg[f"{end}_m"].to_numpy()
        seg[f"{end}_lat"] = np.interp(at, x, frame["lat"].to_numpy())
        seg[f"{end}_lon"] = np.interp(at, x, frame["lon"].to_numpy())
        seg[f"{end}_s"] = np.interp(at, x, t)
    seg["mean_speed_m_s"] = (seg["end_m"] - seg["start_m"]) / np.maximum(
        seg["end_s"] - seg["start_s"], 1e-9
    )
    seg["calibrated"] = bool(meta["calibrated"])
    return seg


def write(frame: pd.DataFrame, path: str, stage: str, drive_id: str, meta: dict) -> None:
    """Write one drive's artifact of ``stage`` (JSON-ready metadata)."""
    rio.write_artifact(frame, path, drive.json_ready({**meta, "stage": stage, "drive": drive_id}))


def read(path: str, stage: str) -> tuple[pd.DataFrame, dict]:
    """Read one drive's artifact of ``stage``: its frame and metadata."""
    art = rio.read_artifact(path, stage=stage)
    return art.table.to_pandas(), art.meta
