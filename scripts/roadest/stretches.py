"""Running the estimators over a drive: stretches between stops, each estimated in time and
resampled onto the distance grid.

See docs/recordings.md (why the band speed, margins, stops).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .conditioning import MIN_SPEED, Recording, band_speed
from .confinement import DX_M, confine, grid_range, signal_band, to_distance_grid
from .units import ROAD_BAND

MARGIN_M = 20.0
"""Distance left out at each end of every estimated stretch (estimator transients), m."""
MIN_CENTRAL_M = 20.0
"""Shortest reported part of a stretch, m (one Welch bin at 0.05 cycles/m, IRI start-up)."""
MIN_STRETCH_M = 2 * MARGIN_M + MIN_CENTRAL_M
"""Shortest stretch between stops that is estimated, m (60 m)."""

# ----------------------------------------------------------------------------- stretches


@dataclasses.dataclass(frozen=True)
class Stretch:
    """A run of samples between stops.

    Attributes
    ----------
    start, stop : int
        Sample indices ``[start, stop)``.
    start_m, end_m : float
        Distance at its first and last sample, m.
    start_s, end_s : float
        Time at its first and last sample, s.
    reason : str or None
        Why it is not estimated (None when it is).
    """

    start: int
    stop: int
    start_m: float
    end_m: float
    start_s: float
    end_s: float
    reason: str | None = None

    @property
    def length_m(self) -> float:
        return self.end_m - self.start_m

    @property
    def mean_speed(self) -> float:
        """Length over duration, m/s."""
        return self.length_m / max(self.end_s - self.start_s, 1e-12)


def find_stretches(
    time: np.ndarray,
    speed: np.ndarray,
    distance: np.ndarray,
    *,
    min_speed: float = MIN_SPEED,
    min_length_m: float = MIN_STRETCH_M,
) -> tuple[list[Stretch], list[dict]]:
    """Split a drive into stretches between stops.

    Parameters
    ----------
    time, speed, distance : ndarray
        Per sample: s, m/s, m.
    min_speed : float
        Samples slower than this (m/s) are stops.
    min_length_m : float
        Stretches shorter than this (m) carry a ``reason`` and are not estimated.

    Returns
    -------
    stretches : list of Stretch
        In time order.
    stops : list of dict
        ``{"start_s", "end_s", "at_m"}`` for each run of stopped samples.
    """
    moving = np.asarray(speed) >= min_speed
    edges = np.flatnonzero(np.diff(np.concatenate([[0], moving.astype(np.int8), [0]])))
    stretches = []
    for a, b in zip(edges[::2], edges[1::2]):
        st = Stretch(
            int(a),
            int(b),
            float(distance[a]),
            float(distance[b - 1]),
            float(time[a]),
            float(time[b - 1]),
        )
        if st.length_m < min_length_m:
            st = dataclasses.replace(
                st,
                reason=f"only {st.length_m:.1f} m between stops; a stretch needs {min_length_m:g} m "
                f"({MARGIN_M:g} m margins at each end plus {MIN_CENTRAL_M:g} m)",
            )
        stretches.append(st)
    stopped = np.flatnonzero(np.diff(np.concatenate([[0], (~moving).astype(np.int8), [0]])))
    stops = [
        {
            "start_s": float(time[a]),
            "end_s": float(time[b - 1]),
            "at_m": float(distance[a]),
        }
        for a, b in zip(stopped[::2], stopped[1::2])
    ]
    return stretches, stops


@dataclasses.dataclass
class StretchEstimate:
    """The road estimated over one stretch.

    Attributes
    ----------
    stretch : Stretch
    k0 : int
        Grid index of ``elevation[0]``.
    elevation : ndarray
        Estimated road on the distance grid over the whole stretch (margins included), m,
        mean removed.
    report : slice
        The part of ``elevation`` outside the margins (what the report uses).
    band_speed : float
        The speed handed to the estimator, m/s.
    info : dict
        The estimator's diagnostics (scalars).
    confined : (float, float) or None
        The band (cycles/m) ``elevation`` was confined to in distance (:func:`confine`).
    """

    stretch: Stretch
    k0: int
    elevation: np.ndarray
    report: slice
    band_speed: float
    info: dict
    confined: tuple[float, float] | None = None


def estimate_drive(
    rec: Recording,
    name: str,
    car,
    *,
    dx: float = DX_M,
    margin_m: float = MARGIN_M,
    min_speed: float = MIN_SPEED,
    band: tuple[float, float] | None = ROAD_BAND,
    signal_top: bool = True,
    **options,
) -> tuple[list[StretchEstimate], list[Stretch], list[dict]]:
    """Estimate the road over every stretch between stops and map it to distance.

    The estimate is confined to ``band`` (:func:`confine`): the recorded signals in time, at
    the stretch's speeds, before the estimator sees them, and the estimated road in distance.

    Parameters
    ----------
    rec : Recording
        From :func:`condition`.
    name : str
        A blind estimator (:data:`roadest.estimators.NAMES`).
    car : roadest.vehicle.QuarterCar
        The nominal vehicle.
    dx : float
        Distance grid spacing, m.
    margin_m : float
        Left out at each end of each stretch, m.
    min_speed : float
        Stop threshold, m/s.
    band : (float, float) or None
        Wavenumber band the estimate is confined to, cycles/m (default
        :data:`roadest.units.ROAD_BAND`); None leaves the signals and the road as they are.
    signal_top : bool
        Confine ``a1`` alone above as well as below (:func:`signal_band`'s ``top``).
    **options
        Passed to the estimator.

    Returns
    -------
    estimates : list of StretchEstimate
        One per estimated stretch.
    skipped : list of Stretch
        Stretches not estimated, each with its ``reason`` (too short, or the estimator
        refused them).
    stops : list of dict
        As :func:`find_stretches`.
    """
    from . import estimators

    def one(st: Stretch, part: slice):
        observed = {s: v[part] for s, v in rec.sensors.items()}
        d = rec.distance[part]
        central = (d >= st.start_m + margin_m) & (d <= st.end_m - margin_m)
        vb = band_speed(rec.speed[part][central])
        if band is not None:
            observed = confine(
                observed,
                rec.dt,
                signal_band(band, rec.speed[part][central], rec.dt, observed, signal_top),
            )
        road, info = estimators.estimate_with_info(name, observed, rec.dt, vb, car, **options)
        k0, elevation = to_distance_grid(d, road, dx)
        if band is not None:
            elevation = confine({"road": elevation}, dx, band)["road"]
        info = {k: np.asarray(v).item() for k, v in info.items() if np.ndim(v) == 0}
        return k0, elevation, vb, info, None if band is None else tuple(band)

    return drive_stretches(
        rec, one, "the estimator refused it", dx=dx, margin_m=margin_m, min_speed=min_speed
    )


def drive_stretches(
    rec: Recording,
    estimate,
    refused: str,
    *,
    dx: float = DX_M,
    margin_m: float = MARGIN_M,
    min_speed: float = MIN_SPEED,
) -> tuple[list[StretchEstimate], list[Stretch], list[dict]]:
    """Every stretch between stops of a recording, estimated by ``estimate``.

    Parameters
    ----------
    rec : Recording
        From :func:`condition`.
    estimate : callable
        ``estimate(stretch, part) -> (k0, elevation, speed, info, confined)``: the road over
        the stretch (rows ``part`` of the recording) on the distance grid from index ``k0``
        (m), the speed it was estimated at (m/s), diagnostics (scalars) and the band
        (cycles/m) the road was confined to in distance (or None); a ``ValueError`` leaves the
        stretch out.
    refused : str
        The reason given for a stretch ``estimate`` refused, before its message.
    dx, margin_m, min_speed : float
        Grid spacing (m), what is left out at each end of a stretch (m), the stop threshold
        (m/s).

    Returns
    -------
    As :func:`estimate_drive` (each road with its mean removed).
    """
    stretches, stops = find_stretches(
        rec.time,
        rec.speed,
        rec.distance,
        min_speed=min_speed,
        min_length_m=2 * margin_m + MIN_CENTRAL_M,
    )
    done, skipped = [], []
    for st in stretches:
        if st.reason is not None:
            skipped.append(st)
            continue
        try:
            k0, elevation, speed, info, confined = estimate(st, slice(st.start, st.stop))
        except ValueError as exc:
            skipped.append(dataclasses.replace(st, reason=f"{refused}: {exc}"))
            continue
        r0, r1 = grid_range(st.start_m, st.end_m, dx, margin_m)
        report = slice(r0 - k0, r1 - k0)
        done.append(
            StretchEstimate(st, k0, elevation - elevation.mean(), report, speed, info, confined)
        )
    return done, skipped, stops
