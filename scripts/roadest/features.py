"""Discrete road features: potholes, humps and transverse joints, as the tyre sees them.

docs/modules.md (roadest.features) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from . import _checks

KINDS = ("pothole", "hump", "joint")
"""Known event kinds."""
HUMP_SHAPES = ("circular", "parabolic", "cosine")
"""Hump profiles (see the module docstring)."""
ENVELOPE_M = 0.25
"""Default tyre footprint (moving-average base), m: ASTM E1926's 250 mm."""
MAX_AMPLITUDE_M = 0.3
"""Largest accepted depth, height, step or groove depth, m."""
GAP_DEPTH_M = 0.01
"""Default depth of a joint's groove below the lower slab, m."""

_FIELDS = {
    "pothole": ("length_m", "depth_m"),
    "hump": ("length_m", "height_m", "shape"),
    "joint": ("step_m", "gap_m", "gap_depth_m"),
}
_REQUIRED = {
    "pothole": ("length_m", "depth_m"),
    "hump": ("length_m", "height_m"),
    "joint": ("step_m",),
}


@dataclasses.dataclass(frozen=True)
class Event:
    """One road feature (fields in metres; those of other kinds stay ``None``).

    Build it directly or from a dict with :func:`check_events`, which validates every field
    and fills the defaults (``shape="circular"``, ``gap_m=0``, ``gap_depth_m=0.01``).
    """

    kind: str
    at_m: float
    length_m: float | None = None
    depth_m: float | None = None
    height_m: float | None = None
    shape: str | None = None
    step_m: float | None = None
    gap_m: float | None = None
    gap_depth_m: float | None = None

    def extent(self) -> tuple[float, float]:
        """Start and end of the event along the road, m (a joint: its groove, or its step)."""
        half = (self.gap_m if self.kind == "joint" else self.length_m) / 2.0
        return self.at_m - half, self.at_m + half

    def to_dict(self) -> dict:
        """The event as a plain dict of its kind's fields (for configs and metadata)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


def _number(where: str, value, *, low: float, high: float, low_open: bool) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    ok = math.isfinite(v) and (v > low if low_open else v >= low) and v <= high
    if not ok:
        if math.isinf(low):
            allowed = "a finite number (m)"
        elif math.isinf(high):
            allowed = f"a finite number {'>' if low_open else '>='} {low:g} m"
        else:
            allowed = f"a finite number in {'(' if low_open else '['}{low:g}, {high:g}] m"
        raise ValueError(f"{where} must be {allowed}, got {value!r}")
    return v


def _check_one(where: str, event) -> Event:
    if isinstance(event, Event):
        event = event.to_dict()
    if not isinstance(event, Mapping):
        raise ValueError(f"{where} must be a dict or an Event, got {type(event).__name__}")
    kind = event.get("kind")
    if kind not in KINDS:
        raise ValueError(f"{where}.kind must be one of {', '.join(KINDS)}, got {kind!r}")
    allowed = ("kind", "at_m", *_FIELDS[kind])
    unknown = sorted(set(event) - set(allowed))
    if unknown:
        raise ValueError(
            f"{where} ({kind}) has unknown field(s) {', '.join(map(str, unknown))}; "
            f"allowed: {', '.join(allowed)}"
        )
    missing = [k for k in ("at_m", *_REQUIRED[kind]) if k not in event]
    if missing:
        raise ValueError(f"{where} ({kind}) lacks required field(s) {', '.join(missing)}")
    at = _number(f"{where}.at_m", event["at_m"], low=-math.inf, high=math.inf, low_open=False)
    amp = dict(low=0.0, high=MAX_AMPLITUDE_M, low_open=True)
    if kind == "pothole":
        length = _number(
            f"{where}.length_m", event["length_m"], low=0.0, high=math.inf, low_open=True
        )
        depth = _number(f"{where}.depth_m", event["depth_m"], **amp)
        return Event(kind, at, length_m=length, depth_m=depth)
    if kind == "hump":
        length = _number(
            f"{where}.length_m", event["length_m"], low=0.0, high=math.inf, low_open=True
        )
        shape = event.get("shape", "circular")
        if shape not in HUMP_SHAPES:
            raise ValueError(
                f"{where}.shape must be one of {', '.join(HUMP_SHAPES)}, got {shape!r}"
            )
        height = _number(f"{where}.height_m", event["height_m"], **amp)
        if shape == "circular" and height > length / 2.0:
            raise ValueError(
                f"{where}.height_m must be <= length_m / 2 = {length / 2:g} m for a circular "
                f"hump (at most a half circle), got {height!r}"
            )
        return Event(kind, at, length_m=length, height_m=height, shape=shape)
    step = _number(
        f"{where}.step_m",
        event["step_m"],
        low=-MAX_AMPLITUDE_M,
        high=MAX_AMPLITUDE_M,
        low_open=False,
    )
    gap = _number(f"{where}.gap_m", event.get("gap_m", 0.0), low=0.0, high=math.inf, low_open=False)
    gap_depth = _number(f"{where}.gap_depth_m", event.get("gap_depth_m", GAP_DEPTH_M), **amp)
    if step == 0.0 and gap == 0.0:
        raise ValueError(f"{where} (joint) needs step_m != 0 or gap_m > 0; both are 0")
    return Event(kind, at, step_m=step, gap_m=gap, gap_depth_m=gap_depth)


def check_events(events, length_m: float | None = None) -> list[Event]:
    """Validate road events and fill their defaults.

    Parameters
    ----------
    events : sequence of dict or Event
        One entry per feature (see the module docstring for the fields of each kind):
        ``kind`` in :data:`KINDS`; ``at_m`` finite; ``length_m > 0``; ``0 < depth_m,
        height_m, gap_depth_m <= 0.3``; ``0 < |step_m| <= 0.3`` or ``gap_m > 0``;
        ``gap_m >= 0``; a circular hump's ``height_m <= length_m / 2``.
    length_m : float, optional
        Length of the road, m: every event must then lie within ``[0, length_m]``.

    Returns
    -------
    list of Event
        The checked events, in the given order.

    Raises
    ------
    ValueError
        Naming the event (``events[i].field``), what is wrong and the allowed range.
    """
    if isinstance(events, (Mapping, Event, str, bytes)) or not isinstance(events, Sequence):
        raise ValueError(f"events must be a list of dicts or Events, got {type(events).__name__}")
    out = [_check_one(f"events[{i}]", e) for i, e in enumerate(events)]
    if length_m is not None:
        length_m = _checks.positive("length_m", length_m)
        tol = 1e-9 * max(1.0, length_m)
        for i, ev in enumerate(out):
            lo, hi = ev.extent()
            if lo < -tol or hi > length_m + tol:
                raise ValueError(
                    f"events[{i}] ({ev.kind} at_m={ev.at_m:g}) spans [{lo:g}, {hi:g}] m, outside "
                    f"the road [0, {length_m:g}] m"
                )
    return out


def _circle_integral(u, radius: float, height: float):
    """Integral from 0 to u of ``sqrt(R^2 - s^2) - (R - h)``, for ``|u| <= half chord``."""
    return (
        0.5 * (u * np.sqrt(radius**2 - u**2) + radius**2 * np.arcsin(u / radius))
        - (radius - height) * u
    )


def _integral(ev: Event, x: np.ndarray) -> np.ndarray:
    """Integral of the event's raw elevation from -inf to ``x``, m^2."""
    if ev.kind == "pothole":
        lo, _ = ev.extent()
        return -ev.depth_m * np.clip(x - lo, 0.0, ev.length_m)
    if ev.kind == "joint":
        lo, hi = ev.extent()
        floor = min(0.0, ev.step_m) - ev.gap_depth_m
        return ev.step_m * np.maximum(x - hi, 0.0) + floor * np.clip(x - lo, 0.0, ev.gap_m)
    half, h = ev.length_m / 2.0, ev.height_m
    u = np.clip(x - ev.at_m, -half, half)
    if ev.shape == "parabolic":
        g = h * (u - 4.0 * u**3 / (3.0 * ev.length_m**2))
        g0 = h * (-half + 4.0 * half**3 / (3.0 * ev.length_m**2))
    elif ev.shape == "cosine":
        k = 2.0 * np.pi / ev.length_m
        g = 0.5 * h * (u + np.sin(k * u) / k)
        g0 = 0.5 * h * (-half + np.sin(-k * half) / k)
    else:
        radius = (half**2 + h**2) / (2.0 * h)
        g = _circle_integral(u, radius, h)
        g0 = _circle_integral(-half, radius, h)
    return g - g0


def raw_profile(n: int, dx: float, events) -> np.ndarray:
    """Elevation of the events alone, without the tyre's enveloping, m.

    Each sample is the feature's exact mean over the cell ``[x_i - dx/2, x_i + dx/2]``.

    Parameters
    ----------
    n : int
        Number of samples (``x = i dx``, ``i = 0 .. n-1``), >= 2.
    dx : float
        Spacing, m.
    events : sequence of dict or Event
        The features (:func:`check_events`); each must lie within ``[0, (n - 1) dx]``.

    Returns
    -------
    ndarray, shape (n,)
        Elevation, m.
    """
    n, dx = _grid(n, dx)
    checked = check_events(events, (n - 1) * dx)
    edges = (np.arange(n + 1) - 0.5) * dx
    out = np.zeros(n)
    for ev in checked:
        out += np.diff(_integral(ev, edges)) / dx
    return out


def _grid(n, dx) -> tuple[int, float]:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"n must be an integer >= 2 (samples of the road), got {n!r}")
    return int(n), _checks.positive("dx", dx)


def _check_envelope(envelope_m) -> float:
    try:
        e = float(envelope_m)
    except (TypeError, ValueError):
        e = math.nan
    if not (math.isfinite(e) and e >= 0.0):
        raise ValueError(f"envelope_m must be a finite length >= 0 m, got {envelope_m!r}")
    return e


def envelope_kernel(dx: float, envelope_m: float = ENVELOPE_M) -> np.ndarray:
    """Weights of the moving average of base ``envelope_m`` on a grid of spacing ``dx``.

    The exact mean over ``[x - envelope_m/2, x + envelope_m/2]`` of the samples' linear
    interpolant: ``w_k = (dx / e) * integral of hat(s/dx - k) over |s| <= e/2``. Symmetric
    (centred), summing to 1; when ``envelope_m = k dx`` it is the trapezoid rule over ``k``
    intervals, i.e. ASTM E1926's 250 mm moving average (the slope over a 250 mm base).

    Parameters
    ----------
    dx : float
        Spacing, m.
    envelope_m : float
        Base length, m (> 0).

    Returns
    -------
    ndarray
        Odd number of weights, centred on the middle one.
    """
    dx = _checks.positive("dx", dx)
    e = _checks.positive("envelope_m", envelope_m)
    h = e / (2.0 * dx)
    k = np.arange(-math.ceil(h), math.ceil(h) + 1, dtype=float)

    def ramp(t):  # integral of the unit hat max(0, 1 - |t|) from -inf to t
        t = np.clip(t, -1.0, 1.0)
        return np.where(t <= 0.0, 0.5 * (1.0 + t) ** 2, 1.0 - 0.5 * (1.0 - t) ** 2)

    w = (ramp(h - k) - ramp(-h - k)) / (2.0 * h)
    return w / w.sum()


def envelope(profile, dx: float, envelope_m: float = ENVELOPE_M) -> np.ndarray:
    """The tyre's enveloping: a centred moving average of base ``envelope_m`` (ASTM E1926).

    Parameters
    ----------
    profile : array_like
        Elevation, m, shape ``(n,)`` or ``(samples, n)``.
    dx : float
        Spacing, m.
    envelope_m : float
        Footprint length, m (default 0.25, ASTM E1926's); 0 returns a copy.

    Returns
    -------
    ndarray
        Smoothed elevation, same shape. Convolution with :func:`envelope_kernel` by
        :func:`scipy.ndimage.convolve1d`; beyond the ends the profile is held at its end value.
    """
    profile = _checks.finite_signal("profile", profile)
    dx = _checks.positive("dx", dx)
    e = _check_envelope(envelope_m)
    if e == 0.0:
        return profile.copy()
    import scipy.ndimage  # deferred: it costs ~0.9 s of start-up per workflow job

    return scipy.ndimage.convolve1d(profile, envelope_kernel(dx, e), axis=-1, mode="nearest")


def feature_profile(n: int, dx: float, events, envelope_m: float = ENVELOPE_M) -> np.ndarray:
    """Elevation of the events alone as the tyre sees them, m, on ``x = i dx``.

    Parameters
    ----------
    n : int
        Number of samples, >= 2.
    dx : float
        Spacing, m.
    events : sequence of dict or Event
        The features (:func:`check_events`), each within ``[0, (n - 1) dx]``.
    envelope_m : float
        Tyre footprint of :func:`envelope`, m (0: the raw cell-averaged shapes).

    Returns
    -------
    ndarray, shape (n,)
        Elevation, m (zero where there is no feature, ``step_m`` after a faulted joint).
    """
    e = _check_envelope(envelope_m)
    return envelope(raw_profile(n, dx, events), dx, e)


def _per_sample(events, samples: int | None):
    """``events`` as one list per sample, or ``None`` if one list serves every sample."""
    if isinstance(events, Sequence) and not isinstance(events, (str, bytes)) and len(events) > 0:
        nested = [isinstance(e, (list, tuple)) for e in events]
        if all(nested):
            if samples is None or len(events) != samples:
                raise ValueError(
                    f"events given per sample must be one list per row of road "
                    f"({samples if samples is not None else 'road is 1-D'}), got {len(events)}"
                )
            return list(events)
        if any(nested):
            raise ValueError(
                "events must be a list of events, or a list of such lists (one per sample)"
            )
    return None


def add_events(road, dx: float, events, envelope_m: float = ENVELOPE_M) -> np.ndarray:
    """A road with features added: ``road + feature_profile(n, dx, events, envelope_m)``.

    Parameters
    ----------
    road : array_like
        Elevation, m, shape ``(n,)`` or ``(samples, n)``, on ``x = i dx``.
    dx : float
        Spacing, m.
    events : sequence of dict or Event, or a sequence of such sequences
        The same features for every sample, or (2-D ``road``) one list per sample.
    envelope_m : float
        Tyre footprint, m (:func:`envelope`).

    Returns
    -------
    ndarray
        Elevation, m, same shape as ``road`` (a new array).
    """
    road = _checks.finite_signal("road", road)
    n = road.shape[-1]
    per = _per_sample(events, road.shape[0] if road.ndim == 2 else None)
    if per is None:
        return road + feature_profile(n, dx, events, envelope_m)
    e = _check_envelope(envelope_m)
    raw = np.stack([raw_profile(n, dx, ev) for ev in per])
    return road + envelope(raw, dx, e)


def random_events(
    length_m: float,
    rate_per_km: float,
    template,
    rng: np.random.Generator,
    *,
    span_m: tuple[float, float] | None = None,
) -> list[Event]:
    """Events of one kind at the positions of a Poisson process along the road.

    Parameters
    ----------
    length_m : float
        Length of the road, m.
    rate_per_km : float
        Mean number of events per km (>= 0).
    template : dict or Event
        The event placed at each position (its ``at_m``, if any, is replaced).
    rng : numpy.random.Generator
        Source of randomness.
    span_m : (float, float), optional
        Interval of the events' ``at_m``, m (default: wherever the whole event fits on the
        road, ``[half, length_m - half]``); the whole event must fit on the road.

    Returns
    -------
    list of Event
        Sorted by ``at_m``. Their number is Poisson with mean
        ``rate_per_km * (span length) / 1000``; given the number, the positions are
        independent and uniform over the span (a homogeneous Poisson process). Events may
        overlap (their elevations add).
    """
    length_m = _checks.positive("length_m", length_m)
    try:
        rate = float(rate_per_km)
    except (TypeError, ValueError):
        rate = math.nan
    if not (math.isfinite(rate) and rate >= 0):
        raise ValueError(f"rate_per_km must be a finite number >= 0 per km, got {rate_per_km!r}")
    if isinstance(template, Event):
        template = template.to_dict()
    if not isinstance(template, Mapping):
        raise ValueError(f"template must be a dict or an Event, got {type(template).__name__}")
    proto = _check_one("template", {**template, "at_m": 0.0})
    lo_ext, hi_ext = proto.extent()
    if span_m is None:
        a, b = -lo_ext, length_m - hi_ext
        if b < a:
            raise ValueError(
                f"the template ({proto.kind}, {hi_ext - lo_ext:g} m long) does not fit on a "
                f"road of length_m={length_m:g}"
            )
    else:
        try:
            a, b = (float(v) for v in span_m)
        except (TypeError, ValueError):
            raise ValueError(f"span_m must be a pair (start, end) in m, got {span_m!r}") from None
        if (
            not (math.isfinite(a) and math.isfinite(b) and a <= b)
            or a + lo_ext < 0
            or b + hi_ext > length_m
        ):
            raise ValueError(
                f"span_m must keep every event on the road: within [{-lo_ext:g}, "
                f"{length_m - hi_ext:g}] m for this template, got {span_m!r}"
            )
    count = rng.poisson(rate * (b - a) / 1000.0)
    at = np.sort(rng.uniform(a, b, size=count))
    return [dataclasses.replace(proto, at_m=float(x)) for x in at]
