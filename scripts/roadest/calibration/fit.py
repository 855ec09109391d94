"""Calibrate a car with a phone once on a reference road, then survey other roads with it.

docs/modules.md (roadest.calibration.fit) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.fft
import scipy.optimize
import scipy.signal

from .. import _checks, confinement, halfcar, iso8608
from .. import spectral as _spectral
from ..artifact_files import atomic_path
from ..conditioning import MIN_SPEED as _MIN_SPEED
from ..halfcar import HalfCar

FIT_FIELDS = (
    "k_front",
    "c_front",
    "k_rear",
    "c_rear",
    "i_pitch",
    "a",
    "x_phone",
    "holder_hz",
    "holder_zeta",
)
"""The half-car fields the calibration fits (the holder's two only for a car with one)."""
BAND_HZ = (0.5, 20.0)
"""Default fit band, Hz (its top end is also kept below 0.2 / dt)."""
COHERENCE_MIN = 0.9
"""Coherence above which the fitted model is trusted."""
PREROLL_S = 5.0
"""Road simulated before the recording's first sample, s (the car's memory)."""
MAX_OFFSET_FIX_M = 0.5
"""Largest correction of an alignment offset the fit may make, m."""
SCREEN_NFEV = 10
"""Evaluations of the fit from each start (the aligned offsets, and one wheelbase either way)
before the best start is fitted to convergence."""
MIN_SPEED = _MIN_SPEED
"""Default slowest speed :func:`estimate_profile` inverts, m/s (slower samples are stops)."""
MIN_RUN = 64
"""Fewest successive samples at or above the minimum speed that are inverted."""
BLOCK_SPREAD = 0.1
"""Largest ``(max - min) / mean`` speed over one knot interval of the blockwise inversion."""
BLOCK_MIN_S = 2.0
"""Shortest knot interval, s (a block spans two intervals)."""
BLOCK_PAD_S = 2.0
"""Data inverted beyond each block's weighted span at each end, s (the inverse's memory)."""
ROAD_BAND = iso8608.ISO_BAND
"""Band where the road drives the vehicle, cycles/m (ISO 8608's)."""
BAND_ORDER = 4
"""Order of the Butterworth band-passes, each applied forwards and backwards (measured at
constant speeds of 10 to 20 m/s: order 2, whose -6 dB edges sit on the trusted band's, cost
the IRI per 100 m 3 to 7 %, order 4 1 to 2 %, order 6 0.5 to 1.4 %)."""
MAX_BAND_NYQUIST = 0.8
"""Highest top of the band kept in time, as a fraction of the Nyquist frequency."""
NOISE_BAND_NYQUIST = _spectral.NOISE_BAND_NYQUIST


def bounds(nominal: HalfCar) -> dict[str, tuple[float, float]]:
    """Physical bounds of each fitted field, given the nominal car's masses and wheelbase.

    Springs 5 to 150 kN/m and dampers 0.2 to 15 kN s/m (passenger cars to light trucks); the
    dynamic index ``I / (M a b)`` 0.4 to 2.5; the centre of gravity 20 % to 80 % of the
    wheelbase behind the front axle; the phone between 0.5 m behind the rear axle and 0.5 m
    ahead of the front one (fitted as ``phone_ahead_of_mid``, its position ahead of the
    wheelbase's midpoint, m, so that the bound holds wherever the centre of gravity is); the
    holder 3 to 40 Hz with a damping ratio 0.01 to 1.
    """
    L, M = nominal.wheelbase, nominal.m_body
    return {
        "k_front": (5e3, 1.5e5),
        "c_front": (200.0, 1.5e4),
        "k_rear": (5e3, 1.5e5),
        "c_rear": (200.0, 1.5e4),
        "i_pitch": (0.4 * M * (0.2 * L) * (0.8 * L), 2.5 * M * (0.5 * L) ** 2),
        "a": (0.2 * L, 0.8 * L),
        "phone_ahead_of_mid": (-0.5 * L - 0.5, 0.5 * L + 0.5),
        "holder_hz": (3.0, 40.0),
        "holder_zeta": (0.01, 1.0),
        "gain": (0.5, 2.0),
    }


@dataclasses.dataclass(frozen=True)
class Drive:
    """One recorded drive: the phone's vertical acceleration and where the car was.

    Attributes
    ----------
    accel : ndarray
        Dynamic vertical acceleration of the phone, m/s^2, shape ``(n,)`` (mean removed).
    dt : float
        Time step, s.
    distance : ndarray
        Distance travelled by the front axle since the first sample, m, shape ``(n,)``.
    """

    accel: np.ndarray
    dt: float
    distance: np.ndarray

    @property
    def speed(self) -> float:
        """Mean speed, m/s."""
        return float((self.distance[-1] - self.distance[0]) / ((self.accel.size - 1) * self.dt))


def drive(accel, dt: float, *, speed: float | None = None, distance=None) -> Drive:
    """A checked :class:`Drive` from an acceleration and either a constant speed (m/s) or
    the distance travelled at each sample (m, non-decreasing)."""
    a = _checks.finite_signal("accel", accel, ndim=(1,), min_length=64)
    dt = _checks.positive("dt", dt)
    if (speed is None) == (distance is None):
        raise ValueError("give exactly one of speed (m/s) or distance (m at each sample)")
    if speed is not None:
        d = _checks.positive("speed", speed) * dt * np.arange(a.size)
    else:
        d = _checks.finite_signal("distance", distance, ndim=(1,))
        if d.shape != a.shape:
            raise ValueError(f"distance must have the shape of accel {a.shape}, got {d.shape}")
        if np.any(np.diff(d) < 0) or d[-1] <= d[0]:
            raise ValueError("distance must be non-decreasing and increase over the drive (m)")
        d = d - d[0]
    return Drive(accel=a - a.mean(), dt=dt, distance=d)


def _fit_band(dt: float, band_hz) -> tuple[float, float]:
    lo, hi = BAND_HZ if band_hz is None else _checks.band("band_hz", band_hz, upper=0.5 / dt)
    return lo, min(hi, 0.2 / dt)


def _wheel_inputs(d: Drive, profile, dx: float, offset: float, wheelbase: float):
    """Road under each wheel from ``PREROLL_S`` before the first sample to the last, m,
    and the number of pre-roll samples (before the drive the car ran at its first speed)."""
    n_pre = int(round(PREROLL_S / d.dt))
    v0 = max(d.distance[10] / (10 * d.dt), 0.1)  # the first samples' speed, m/s
    pre = d.distance[0] - v0 * d.dt * np.arange(n_pre, 0, -1)
    s = offset + np.concatenate([pre, d.distance])
    x = np.arange(profile.size) * dx
    return np.interp(s, x, profile), np.interp(s - wheelbase, x, profile), n_pre


class _Predictor:
    """The spectra of the road under each wheel of one drive, and the recorded spectrum:
    everything the fit's residual needs that does not change with the car."""

    def __init__(self, d: Drive, profile, dx, offset, wheelbase, band):
        rf, rr, self.n_pre = _wheel_inputs(d, profile, dx, offset, wheelbase)
        self.n = d.accel.size
        self.nfft = scipy.fft.next_fast_len(rf.size + self.n, real=True)
        self.f = scipy.fft.rfftfreq(self.nfft, d.dt)
        self.RF = scipy.fft.rfft(rf - rf[0], self.nfft)
        self.RR = scipy.fft.rfft(rr - rr[0], self.nfft)
        self.window = scipy.signal.get_window("hann", self.n)
        fw = scipy.fft.rfftfreq(self.n, d.dt)
        self.sel = (fw >= band[0]) & (fw <= band[1])
        self.rec = scipy.fft.rfft(self.window * d.accel)[self.sel]
        self.scale = 1.0 / max(np.sqrt(np.sum(np.abs(self.rec) ** 2)), 1e-300)
        self.keep = self.f <= 1.25 * band[1]  # the model is evaluated up to just past the band
        self.speed = d.speed
        self.dt = d.dt

    def predict(self, car: HalfCar, gain: float, shift_m: float) -> np.ndarray:
        """Predicted phone acceleration at the recording's samples, m/s^2."""
        f, k = self.f[self.keep], self.keep
        h = halfcar.phone_axle_responses(car, f)
        phase = np.exp(2j * np.pi * f * shift_m / self.speed)
        spec = np.zeros(self.f.size, complex)
        spec[k] = gain * phase * (h[0] * self.RF[k] + h[1] * self.RR[k])
        y = scipy.fft.irfft(spec, self.nfft)
        y = y[self.n_pre : self.n_pre + self.n]
        return y - y.mean()

    def residual(self, car: HalfCar, gain: float, shift_m: float) -> np.ndarray:
        r = scipy.fft.rfft(self.window * self.predict(car, gain, shift_m))[self.sel] - self.rec
        return self.scale * np.concatenate([r.real, r.imag])

    def residuals(self, h: np.ndarray, gain: np.ndarray, shift_m: np.ndarray) -> np.ndarray:
        """:meth:`residual` of ``k`` cars at once: ``h`` their phone responses on
        ``f[keep]`` (:func:`roadest.halfcar.phone_axle_responses_many`, ``(k, 2, nf)``),
        ``gain`` and ``shift_m`` of shape ``(k,)``; returns ``(k, 2 * bins)``."""
        f, k = self.f[self.keep], self.keep
        phase = np.exp(2j * np.pi * f[None, :] * (shift_m[:, None] / self.speed))
        spec = np.zeros((h.shape[0], self.f.size), complex)
        spec[:, k] = gain[:, None] * phase * (h[:, 0] * self.RF[k] + h[:, 1] * self.RR[k])
        y = scipy.fft.irfft(spec, self.nfft, axis=-1)[:, self.n_pre : self.n_pre + self.n]
        y = y - y.mean(axis=-1, keepdims=True)
        r = scipy.fft.rfft(self.window * y, axis=-1)[:, self.sel] - self.rec
        return self.scale * np.concatenate([r.real, r.imag], axis=-1)


def _nominal_prediction(nominal: HalfCar, profile, dx: float, speed: float, dt: float):
    """The nominal model's phone acceleration along the whole profile at a constant speed:
    ``(positions of the front axle, m; acceleration, m/s^2)``."""
    t = np.arange(int(((profile.size - 1) * dx) / (speed * dt)) + 1) * dt
    full = Drive(accel=np.zeros(t.size), dt=dt, distance=speed * t)
    p = _Predictor(full, profile, dx, 0.0, nominal.wheelbase, (0.0, 0.5 / dt))
    return speed * t, p.predict(nominal, 1.0, 0.0)


def align(
    nominal: HalfCar,
    profile,
    dx: float,
    d: Drive,
    offsets: tuple[float, float] | None = None,
) -> tuple[float, float]:
    """Where the recording starts on the reference profile, by cross-correlation.

    Parameters
    ----------
    nominal : HalfCar
        The model that predicts the acceleration (any plausible car will do: the
        correlation's peak is set by the road, the car only filters it).
    profile : ndarray
        Reference elevation at ``x = j * dx``, m.
    dx : float
        Spacing, m.
    d : Drive
        The recording.
    offsets : (float, float), optional
        Range of front-axle positions (m on the profile) at the first sample to search;
        default every offset that keeps the drive on the profile.

    Returns
    -------
    offset : float
        Front axle's position on the profile at the first sample, m.
    correlation : float
        Correlation coefficient at the peak (low values: the road is not this one).
    """
    profile = _checks.finite_signal("profile", profile, ndim=(1,))
    dx = _checks.positive("dx", dx)
    span = (profile.size - 1) * dx
    top = span - d.distance[-1]
    if top <= 0:
        raise ValueError(
            f"the drive ({d.distance[-1]:.1f} m) is longer than the profile ({span:.1f} m)"
        )
    lo, hi = (0.0, top) if offsets is None else _checks.band("offsets", offsets, upper=top)
    xs, pred = _nominal_prediction(nominal, profile, dx, d.speed, d.dt)
    band = _fit_band(d.dt, None)
    sos = scipy.signal.butter(2, band, btype="band", output="sos", fs=1.0 / d.dt)
    pred = scipy.signal.sosfiltfilt(sos, pred)
    rec = scipy.signal.sosfiltfilt(sos, d.accel)
    rec = (rec - rec.mean()) / (np.std(rec) * rec.size)
    step = d.speed * d.dt / 4.0
    cand = np.arange(lo, hi + step / 2, step)
    corr = np.empty(cand.size)
    for i, x0 in enumerate(cand):
        p = np.interp(x0 + d.distance, xs, pred)
        corr[i] = np.dot(rec, p - p.mean()) / max(np.std(p), 1e-300)
    k = int(np.argmax(corr))
    shift = 0.0
    if 0 < k < cand.size - 1:
        c0, c1, c2 = corr[k - 1 : k + 2]
        den = c0 - 2 * c1 + c2
        shift = 0.5 * (c0 - c2) / den if den < 0 else 0.0
    return float(cand[k] + shift * step), float(corr[k])


@dataclasses.dataclass(frozen=True)
class Calibration:
    """A calibrated car with a phone: the fitted half-car and what the fit can vouch for.

    Attributes
    ----------
    car : HalfCar
        The fitted model (masses, tyres and wheelbase as the nominal car's).
    gain : float
        Scale of the phone's accelerometer (recorded over modelled acceleration).
    offsets_m : tuple of float
        Front axle's position on the reference profile at each drive's first sample, m.
    speeds : tuple of float
        Mean speed of each calibration drive, m/s.
    r2 : tuple of float
        Per drive, ``1 - |recorded - predicted|^2 / |recorded|^2`` over the fit band.
    band_hz : tuple of float
        Fit band, Hz.
    trusted_hz : tuple of (float, float)
        Per drive, the band around the body's modes where the coherence between predicted and
        recorded acceleration is at least :data:`COHERENCE_MIN`, Hz.
    on_bound : tuple of str
        Fitted parameters that ended on a bound (empty for a sound fit).
    iri_gain : float
        Gain on the IRI of :func:`estimate_profile` (1: none; see :func:`calibrate_iri_gain`).
    iri_speed_exponent : float
        Exponent ``beta`` of the speed-dependent gain ``(v / iri_speed_ref_m_s) ** beta`` on
        each inverted block at its speed ``v`` (0: none; fitted by
        :func:`roadest.calibration.calibrate_iri`).
    iri_speed_ref_m_s : float
        Speed at which the speed-dependent gain is 1, m/s.
    source : str
        ``"profile"`` (fitted to a reference profile, :func:`calibrate`) or ``"section_iri"``
        (fitted to a reference IRI per section, :func:`roadest.calibration.calibrate_iri`).
    """

    car: HalfCar
    gain: float
    offsets_m: tuple
    speeds: tuple
    r2: tuple
    band_hz: tuple
    trusted_hz: tuple
    on_bound: tuple = ()
    iri_gain: float = 1.0
    iri_speed_exponent: float = 0.0
    iri_speed_ref_m_s: float = 15.0
    source: str = "profile"

    def speed_gain(self, v: float) -> float:
        """The gain on a block inverted at speed ``v`` (m/s): ``iri_gain`` times the
        speed-dependent gain (exactly ``iri_gain`` without one)."""
        if self.iri_speed_exponent == 0.0:
            return self.iri_gain
        return self.iri_gain * (v / self.iri_speed_ref_m_s) ** self.iri_speed_exponent

    @property
    def trusted_cycles_m(self) -> tuple:
        """Per drive, :attr:`trusted_hz` divided by the drive's speed, cycles/m."""
        return tuple((lo / v, hi / v) for (lo, hi), v in zip(self.trusted_hz, self.speeds))

    def to_dict(self) -> dict:
        """Plain Python types (YAML- and JSON-safe)."""
        out = dataclasses.asdict(self)
        out["car"] = {k: v for k, v in self.car.as_dict().items()}
        for k in ("offsets_m", "speeds", "r2", "band_hz", "on_bound"):
            out[k] = list(out[k])
        out["trusted_hz"] = [list(b) for b in self.trusted_hz]
        return out

    @classmethod
    def from_dict(cls, data: dict) -> Calibration:
        """Inverse of :meth:`to_dict`; ``ValueError`` naming a missing or unknown key."""
        fields = {f.name for f in dataclasses.fields(cls)}
        missing = {f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING}
        if not isinstance(data, dict) or missing - set(data) or set(data) - fields:
            got = sorted(data) if isinstance(data, dict) else type(data).__name__
            raise ValueError(f"a calibration needs the keys {sorted(fields)}, got {got}")
        kw = dict(data)
        kw["car"] = HalfCar(**kw["car"])
        for k in ("offsets_m", "speeds", "r2", "band_hz", "on_bound"):
            kw[k] = tuple(kw.get(k, ()))
        kw["trusted_hz"] = tuple(tuple(float(x) for x in b) for b in kw["trusted_hz"])
        return cls(**kw)

    def to_yaml(self, path: str) -> None:
        """Write to ``path`` atomically (:func:`roadest.artifact_files.atomic_path`)."""
        import yaml

        with atomic_path(path) as tmp, open(tmp, "w") as fh:
            yaml.safe_dump(self.to_dict(), fh, sort_keys=False)

    @classmethod
    def from_yaml(cls, path: str) -> Calibration:
        """Read a file written by :meth:`to_yaml`."""
        import yaml

        with open(path) as fh:
            return cls.from_dict(yaml.safe_load(fh))


def _fit_names(nominal: HalfCar, held=()) -> list[str]:
    names = ["phone_ahead_of_mid" if n == "x_phone" else n for n in FIT_FIELDS]
    if nominal.holder_hz is None:
        names = [n for n in names if not n.startswith("holder")]
    return [n for n in names if not is_held(n, held)] + ["gain"]


def is_held(name: str, held) -> bool:
    """Whether the fitted parameter ``name`` is held by the given HalfCar fields ``held``
    (``a`` by ``a`` or ``b``, ``phone_ahead_of_mid`` by ``x_phone``)."""
    if name == "a":
        return "a" in held or "b" in held
    if name == "phone_ahead_of_mid":
        return "x_phone" in held
    return name in held


def _phone_ahead_of_mid(car: HalfCar) -> float:
    """The phone's position ahead of the wheelbase's midpoint, m."""
    return car.x_phone - 0.5 * (car.a - car.b)


def _start(nominal: HalfCar, names: list[str]) -> list[float]:
    """The nominal car's value of each fitted parameter (the gain 1)."""
    named = {"phone_ahead_of_mid": _phone_ahead_of_mid(nominal), "gain": 1.0}
    return [named[n] if n in named else getattr(nominal, n) for n in names]


def _unpack(p, names, scales, nominal: HalfCar):
    vals = dict(zip(names, p[: len(names)] * scales[: len(names)]))
    gain = vals.pop("gain")
    _geometry(vals, nominal)
    return nominal.replace(**vals), gain, p[len(names) :] * scales[len(names) :]


def _geometry(vals: dict, nominal: HalfCar) -> None:
    """``b`` and ``x_phone`` in ``vals`` from the fitted ``a`` and ``phone_ahead_of_mid``;
    a held one leaves the nominal car's fields (``a`` and ``b``, or ``x_phone``) as they are."""
    if "a" in vals:
        vals["b"] = nominal.wheelbase - vals["a"]
    if "phone_ahead_of_mid" in vals:
        a, b = vals.get("a", nominal.a), vals.get("b", nominal.b)
        vals["x_phone"] = vals.pop("phone_ahead_of_mid") + 0.5 * (a - b)


def _unpack_many(ps, names, scales, nominal: HalfCar):
    """:func:`_unpack` of the rows of ``ps``: the cars' fields (arrays, for
    :func:`roadest.halfcar.phone_axle_responses_many`), their gains and offset shifts."""
    m = len(names)
    vals = dict(zip(names, (ps[:, :m] * scales[:m]).T))
    gain = vals.pop("gain")
    _geometry(vals, nominal)
    fields = {f: getattr(nominal, f) for f in halfcar.UNITS} | vals
    return fields, gain, ps[:, m:] * scales[m:]


def _forward_steps(p, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """``p`` and ``p`` stepped along each coordinate in turn (rows), and the steps: the
    forward differences ``scipy.optimize.least_squares`` takes by default (``"2-point"``,
    relative step ``sqrt(eps)``, reversed or shortened to stay within the bounds)."""
    h = np.sqrt(np.finfo(float).eps) * np.where(p >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(p))
    h = (p + h) - p
    below, above = p - lo, hi - p
    x = p + h
    violated = (x < lo) | (x > hi)
    fitting = np.abs(h) <= np.maximum(below, above)
    h = np.where(violated & fitting, -h, h)
    h = np.where(~fitting & (above >= below), above, h)
    h = np.where(~fitting & (above < below), -below, h)
    ps = np.tile(p, (p.size + 1, 1))
    ps[1:] += np.diag(h)
    h = ps[1:].diagonal() - p
    return ps, h


def _jacobian(preds, p, bounds_, names, scales, nominal: HalfCar) -> np.ndarray:
    """Jacobian of the fit's residual at ``p`` (scaled parameters) by forward differences,
    every step's residual computed in one batch (:func:`_forward_steps`)."""
    ps, h = _forward_steps(p, *bounds_)
    fields, gain, shifts = _unpack_many(ps, names, scales, nominal)
    # the steps in the gain and the offsets leave the car as it is: its response once
    car_rows = len(names) - 1  # the car's parameters come first, the gain last
    _, first, row = np.unique(ps[:, :car_rows], axis=0, return_index=True, return_inverse=True)
    cars = {k: v if np.ndim(v) == 0 or v is None else v[first] for k, v in fields.items()}
    r = np.concatenate(
        [
            q.residuals(halfcar.phone_axle_responses_many(cars, q.f[q.keep])[row], gain, s)
            for q, s in zip(preds, shifts.T)
        ],
        axis=-1,
    )
    return ((r[1:] - r[0]) / h[:, None]).T


def _trusted_band(pred, rec, dt, band) -> tuple[float, float]:
    """Contiguous band around the coherence's peak within ``band`` where it is >= the
    threshold, Hz (Welch segments of ~10 s)."""
    f, coh = scipy.signal.coherence(pred, rec, fs=1.0 / dt, nperseg=min(pred.size, int(10 / dt)))
    inb = (f >= band[0]) & (f <= band[1])
    ok = inb & (coh >= COHERENCE_MIN)
    if not np.any(ok):
        return (math.nan, math.nan)
    k = int(np.argmax(np.where(inb, coh, -1.0)))
    lo = hi = k
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    while hi < f.size - 1 and ok[hi + 1]:
        hi += 1
    return (float(f[lo]), float(f[hi]))


def calibrate(
    drives: list[Drive],
    profile,
    dx: float,
    nominal: HalfCar = halfcar.SEDAN,
    *,
    offsets_m: list[float | None] | None = None,
    band_hz: tuple[float, float] | None = None,
    held: tuple = (),
) -> Calibration:
    """Fit a half-car to drives over a reference profile (module docstring).

    Parameters
    ----------
    drives : list of Drive
        Recordings over the reference road (see :func:`drive`), at one or more speeds; two
        speeds at least 1.3 times apart tell the wheelbase delay from the car's own phase.
    profile : ndarray
        Reference elevation at ``x = j * dx``, m (e.g. from a profiler).
    dx : float
        Spacing, m.
    nominal : HalfCar
        Starting point and the fixed masses, tyres and wheelbase (measure the wheelbase).
        Where its holder's frequency or damping ratio ends on a bound, the holder's
        resonance is not seen in the fit band: the rigid mount (``holder_hz=None``) is fitted
        too and kept if fewer parameters end on a bound.
    offsets_m : list, optional
        Known position of the front axle on the profile at each drive's first sample, m
        (None entries, or None: found by :func:`align`, and then also tried one wheelbase
        either way, module docstring); the fit corrects each by up to
        :data:`MAX_OFFSET_FIX_M`.
    band_hz : (float, float), optional
        Fit band, Hz (default :data:`BAND_HZ`).
    held : tuple of str
        HalfCar fields the user measured: held as ``nominal``'s, not fitted (``a`` or ``b``
        holds the centre of gravity, ``x_phone`` the phone, ``holder_hz`` or
        ``holder_zeta`` the mount).

    Returns
    -------
    Calibration
    """
    if not drives or not all(isinstance(d, Drive) for d in drives):
        raise ValueError("drives must be a non-empty list of calibration.Drive (see drive())")
    profile = _checks.finite_signal("profile", profile, ndim=(1,))
    dx = _checks.positive("dx", dx)
    given = [None] * len(drives) if offsets_m is None else list(offsets_m)
    if len(given) != len(drives):
        raise ValueError(
            f"offsets_m must have one entry per drive ({len(drives)}), got {len(given)}"
        )
    offs = [
        align(nominal, profile, dx, d)[0] if o is None else float(o) for d, o in zip(drives, given)
    ]
    band = _fit_band(min(d.dt for d in drives), band_hz)
    aligned = [o is None for o in given]
    unknown = sorted(set(held) - set(halfcar.UNITS))
    if unknown:
        raise ValueError(f"held: unknown HalfCar field(s) {', '.join(unknown)}")
    fitted = _fit(drives, profile, dx, nominal, offs, aligned, band, held)
    mount_given = "holder_hz" in held or "holder_zeta" in held
    if any(n.startswith("holder") for n in fitted.on_bound) and not mount_given:
        rigid = _fit(
            drives, profile, dx, nominal.replace(holder_hz=None), offs, aligned, band, held
        )
        if len(rigid.on_bound) < len(fitted.on_bound):
            return rigid
    return fitted


def _fit(drives, profile, dx: float, nominal: HalfCar, offs, aligned, band, held=()) -> Calibration:
    """:func:`calibrate`'s fit from the nominal car and the offsets (m); those that were
    ``aligned`` (not given) are also tried one wheelbase either way."""
    names = _fit_names(nominal, held)
    lims = bounds(nominal)
    x0 = np.array(_start(nominal, names) + [0.0] * len(drives))
    scales = np.r_[np.maximum(np.abs(x0[: len(names) - 1]), 0.1), 1.0, [0.1] * len(drives)]
    lo = np.array([lims[n][0] for n in names] + [-MAX_OFFSET_FIX_M] * len(drives)) / scales
    hi = np.array([lims[n][1] for n in names] + [MAX_OFFSET_FIX_M] * len(drives)) / scales
    x0 = np.clip(x0 / scales, lo, hi)

    def fit(preds, start, max_nfev=None):
        def residual(p):
            car, gain, shifts = _unpack(p, names, scales, nominal)
            return np.concatenate([q.residual(car, gain, s) for q, s in zip(preds, shifts)])

        def jac(p):
            return _jacobian(preds, p, (lo, hi), names, scales, nominal)

        return scipy.optimize.least_squares(
            residual, start, jac=jac, bounds=(lo, hi), x_scale="jac", method="trf",
            max_nfev=max_nfev,
        )  # fmt: skip

    # The aligned offsets one wheelbase either way too: where the phone's response is mostly
    # the rear axle's (a phone behind the centre of gravity), the recording matches the road
    # also with the rear wheel taken for the front one.
    span = (profile.size - 1) * dx
    tries = []
    for k in (0.0, -1.0, 1.0) if any(aligned) else (0.0,):
        starts = [o + k * nominal.wheelbase * a for o, a in zip(offs, aligned)]
        if not k or all(0.0 <= o <= span - d.distance[-1] for o, d in zip(starts, drives)):
            preds = [
                _Predictor(d, profile, dx, o, nominal.wheelbase, band)
                for d, o in zip(drives, starts)
            ]
            tries.append((starts, preds))
    if len(tries) > 1:
        screened = [fit(preds, x0, SCREEN_NFEV) for _, preds in tries]
        k = int(np.argmin([sol.cost for sol in screened]))
        x0 = screened[k].x
        tries = [tries[k]]
    offs, preds = tries[0]
    sol = fit(preds, x0)
    car, gain, shifts = _unpack(sol.x, names, scales, nominal)
    edge = np.minimum(sol.x - lo, hi - sol.x) < 1e-3 * (hi - lo)
    labels = names + [f"offset_fix_{i}" for i in range(len(drives))]
    r2, trusted = [], []
    for q, d, s in zip(preds, drives, shifts):
        res = q.residual(car, gain, s)
        r2.append(float(1.0 - np.sum(res**2)))  # residual is scaled by the recording's norm
        trusted.append(_trusted_band(q.predict(car, gain, s), d.accel, d.dt, band))
    return Calibration(
        car=car,
        gain=float(gain),
        offsets_m=tuple(float(o + s) for o, s in zip(offs, shifts)),
        speeds=tuple(d.speed for d in drives),
        r2=tuple(r2),
        band_hz=tuple(band),
        trusted_hz=tuple(trusted),
        on_bound=tuple(n for n, e in zip(labels, edge) if e),
    )


def _trusted_hz(calibration: Calibration) -> tuple[float, float]:
    """The band (Hz) the inversion keeps: the hull of the calibration's finite
    :attr:`Calibration.trusted_hz` (the model's validity is the car's, in Hz; a drive's
    coherence is narrower only where its road excited the car less), else its fit band."""
    bands = [b for b in calibration.trusted_hz if all(math.isfinite(v) for v in b)]
    if not bands:
        if calibration.trusted_hz or len(calibration.band_hz) != 2:
            raise ValueError(
                "the calibration has no band where its model is trusted (every trusted_hz is "
                "NaN: predicted and recorded acceleration were never coherent); recalibrate"
            )
        return _checks.band("calibration.band_hz", calibration.band_hz)
    return min(b[0] for b in bands), max(b[1] for b in bands)


def output_band(calibration: Calibration, v: np.ndarray) -> tuple[float, float]:
    """The spatial band (cycles/m) :func:`estimate_profile` confines its output to.

    The hull of the calibration's :attr:`Calibration.trusted_cycles_m` (a calibration without
    drives: its trusted band in Hz over the run's fastest and slowest speeds ``v``, m/s),
    within the road's band (:data:`roadest.units.ROAD_BAND`).
    """
    return _trusted_cycles_m(calibration, _trusted_hz(calibration), np.asarray(v, dtype=float))


def _trusted_cycles_m(calibration: Calibration, band_hz, v: np.ndarray) -> tuple[float, float]:
    """:func:`output_band` given the trusted band in Hz ``band_hz``."""
    bands = [b for b in calibration.trusted_cycles_m if all(math.isfinite(x) for x in b)]
    if bands:
        lo, hi = min(b[0] for b in bands), max(b[1] for b in bands)
    else:
        lo, hi = band_hz[0] / v.max(), band_hz[1] / v.min()
    return max(lo, ROAD_BAND[0]), min(hi, ROAD_BAND[1])


def _runs(distance: np.ndarray, dt: float, min_speed: float) -> tuple[np.ndarray, list]:
    """Speed at each sample (m/s) and the runs ``[i0, i1)`` of at least :data:`MIN_RUN`
    samples at ``>= min_speed``; ``ValueError`` when there is none."""
    v = np.gradient(distance, dt)
    moving = v >= min_speed
    edges = np.flatnonzero(np.diff(np.concatenate([[0], moving.astype(np.int8), [0]])))
    runs = [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2]) if b - a >= MIN_RUN]
    if not runs:
        raise ValueError(
            f"the speed must be >= {min_speed:g} m/s over at least {MIN_RUN} successive samples; "
            f"it is {v.min():.3g} to {v.max():.3g} m/s (cut the stops out, or give the speed in m/s)"
        )
    return v, runs


def _knots(v: np.ndarray, dt: float, spread: float, min_s: float) -> list[int]:
    """Indices ``0 = c_0 < ... < c_K = n - 1`` cutting a run's speeds ``v`` (m/s) into
    intervals over which ``(max - min) / mean <= spread``, each at least ``min_s`` seconds
    (the last one absorbs a shorter rest); one interval at a constant speed."""
    n, m = v.size, max(2, int(round(min_s / dt)))
    knots = [0]
    while n - 1 - knots[-1] > 0:
        c = knots[-1]
        w = v[c:]
        mean = np.cumsum(w) / np.arange(1, w.size + 1)
        ok = (np.maximum.accumulate(w) - np.minimum.accumulate(w)) <= spread * mean
        j = c + max(m, int(np.argmin(ok)) if not ok.all() else w.size)
        knots.append(n - 1 if j >= n - 1 - m else j)
    return knots


def _levels(P, f, u, band_hz, noise_band_hz) -> tuple[float, np.ndarray]:
    """Road level Gd(n0) (m^3) and white-noise PSD ((m/s^2)^2/Hz, shape ``(1,)``) fitted
    together to the periodogram ``P`` by Whittle's likelihood (the periodogram's own:
    ``sum log E + P / E`` with ``E = Gd u + N``) over the kept band and the noise band,
    ``u = |H|^2 n0^2 v / f^2`` the calibrated model's response per unit Gd. A noise floor read
    off the noise band alone takes the road's share of it for noise (a phone on a holder still
    responds at half the Nyquist frequency of a 50 Hz logger); the likelihood also counts what
    the model leaves unexplained in the band (e.g. leakage into its wheelbase notches)."""
    sel = ((f >= band_hz[0]) & (f <= band_hz[1])) | (
        (f >= noise_band_hz[0]) & (f <= noise_band_hz[1])
    )
    nsel = (f >= noise_band_hz[0]) & (f <= noise_band_hz[1])
    if nsel.sum() < 4 or sel.sum() < 8:
        raise ValueError(
            f"the noise band {noise_band_hz[0]:.3g} to {noise_band_hz[1]:.3g} Hz holds "
            f"{nsel.sum()} FFT bins (need >= 4): the block is too short or the band lies "
            "beyond Nyquist"
        )
    p, uu = P[sel], u[sel]
    scale = p.mean()
    p, uu = p / scale, uu / scale

    def nll(th):
        e = np.exp(th[0]) * uu + np.exp(th[1])
        r = p / e
        g = 1.0 / e - r / e
        return np.sum(np.log(e) + r), np.array(
            [np.sum(g * uu) * np.exp(th[0]), np.sum(g) * np.exp(th[1])]
        )

    x0 = np.log([max(np.sum(p) / np.sum(uu), 1e-30), max(P[nsel].mean() / scale, 1e-12)])
    th = scipy.optimize.minimize(nll, x0, jac=True, method="BFGS").x
    return float(np.exp(th[0])), np.array([float(np.exp(th[1])) * scale])


def _invert_block(calibration, a, dt, v, band_hz, noise_band_hz) -> np.ndarray:
    """Wiener inversion of one block at its mean speed ``v`` (m/s), limited to ``band_hz``
    by the zero-phase gain of a Butterworth band-pass (:func:`roadest.confinement.band_gain`,
    the same at every rate), on the block's mirror extension: road in time, m."""
    xe, nfft = _spectral.extend(a[None, :], "reflect")
    f = _spectral.frequencies(nfft, dt)
    X, P = _spectral.periodogram(xe, dt, nfft)
    car = calibration.car
    h = halfcar.phone_axle_responses(car, f)
    H = calibration.gain * (h[0] + h[1] * np.exp(-2j * np.pi * f * car.wheelbase / v))
    gain2 = np.abs(H) ** 2
    nyq = 0.5 / dt
    nb = noise_band_hz or (
        max(band_hz[1], NOISE_BAND_NYQUIST[0] * nyq),
        NOISE_BAND_NYQUIST[1] * nyq,
    )
    gd, noise = _levels(P[0], f, gain2 * _spectral.road_shape(f, v), band_hz, nb)
    S = gd * _spectral.road_shape(f, v)[None, :]
    noise = np.maximum(noise, _spectral.MIN_NOISE_REL * np.max(gain2 * S))
    b2 = confinement.band_gain(f, band_hz, BAND_ORDER)
    w = b2 * np.conj(H) * S / (gain2 * S + noise[:, None])
    w[:, 0] = 0.0
    return scipy.fft.irfft(w * X, n=nfft, axis=-1)[0, : a.size]


def _invert_run(calibration, a, v, dt, band_hz, noise_band_hz) -> np.ndarray:
    """Road in time over one run (m): blocks between knots (:func:`_knots`), each inverted
    at its own weighted mean speed over its span padded by :data:`BLOCK_PAD_S`, cross-faded
    by raised cosines that sum to one (Hann windows at 50 % overlap for equal intervals)."""
    knots = _knots(v, dt, BLOCK_SPREAD, BLOCK_MIN_S)
    pad = int(round(BLOCK_PAD_S / dt))
    n, road, done = a.size, np.zeros(a.size), {}
    for k, c in enumerate(knots):
        lo, hi = knots[max(k - 1, 0)], knots[min(k + 1, len(knots) - 1)]
        wt = np.zeros(n)
        if k > 0:
            s = (np.arange(lo, c + 1) - lo) / (c - lo)
            wt[lo : c + 1] = np.sin(0.5 * np.pi * s) ** 2
        if k < len(knots) - 1:
            s = (np.arange(c, hi + 1) - c) / (hi - c)
            wt[c : hi + 1] = np.cos(0.5 * np.pi * s) ** 2
        i0, i1 = max(lo - pad, 0), min(hi + pad + 1, n)
        vb = float(np.sum(wt * v) / np.sum(wt))
        top = min(band_hz[1], ROAD_BAND[1] * vb, MAX_BAND_NYQUIST * 0.5 / dt)
        band = (max(band_hz[0], ROAD_BAND[0] * vb), top)
        key = (i0, i1, round(vb, 9))
        if key not in done:
            seg = a[i0:i1] - a[i0:i1].mean()
            done = {key: _invert_block(calibration, seg, dt, vb, band, noise_band_hz)}
            if calibration.iri_speed_exponent != 0.0:
                done[key] = done[key] * (calibration.speed_gain(vb) / calibration.iri_gain)
        road[i0:i1] += wt[i0:i1] * done[key]
    return road


def estimate_profile(
    calibration: Calibration,
    accel,
    dt: float,
    *,
    speed: float | None = None,
    distance=None,
    dx: float = 0.05,
    noise_band_hz: tuple[float, float] | None = None,
    min_speed: float = MIN_SPEED,
) -> tuple[np.ndarray, np.ndarray]:
    """The road under the front wheel from the phone's acceleration and a calibrated car.

    Blockwise Wiener inversion of ``gain (H_f + H_r exp(-2 pi i f L / v))`` at each block's
    own speed, confined to the trusted band (module docstring, "Inverse").

    Parameters
    ----------
    calibration : Calibration
        From :func:`calibrate` (its :attr:`Calibration.iri_gain` scales the profile too).
    accel : ndarray
        Phone's vertical acceleration, m/s^2, shape ``(n,)`` (mean removed here).
    dt : float
        Time step, s.
    speed : float, optional
        Constant speed, m/s; or
    distance : ndarray, optional
        Distance travelled at each sample, m, non-decreasing (any speed profile).
    dx : float
        Spacing of the returned profile, m.
    noise_band_hz : (float, float), optional
        Band of the noise-floor estimate, Hz (default: from the top of the trusted band, or
        50 % of Nyquist if higher, to 95 % of Nyquist).
    min_speed : float
        Samples slower than this (m/s) are not inverted (stops); default :data:`MIN_SPEED`.

    Returns
    -------
    x : ndarray
        Distance of the front axle from its position at the first sample, m, ``x = j dx``.
    road : ndarray
        Elevation, m, band-limited (module docstring); NaN where the car was slower than
        ``min_speed`` (or in a moving run shorter than :data:`MIN_RUN` samples).
    """
    a = _checks.finite_signal("accel", accel, ndim=(1,), min_length=64)
    dt, dx = _checks.positive("dt", dt), _checks.positive("dx", dx)
    min_speed = _checks.positive("min_speed", min_speed)
    dist = drive(a, dt, speed=speed, distance=distance).distance
    band_hz = _trusted_hz(calibration)
    v, runs = _runs(dist, dt, min_speed)
    x = np.arange(int(np.floor(dist[-1] / dx + 1e-9)) + 1) * dx
    out = np.full(x.size, np.nan)
    for i0, i1 in runs:
        road_t = _invert_run(calibration, a[i0:i1], v[i0:i1], dt, band_hz, noise_band_hz)
        k0, vals = confinement.to_distance_grid(dist[i0:i1], road_t, dx)
        nb = _trusted_cycles_m(calibration, band_hz, v[i0:i1])
        if vals.size > 1:
            out[k0 : k0 + vals.size] = (
                confinement.confine({"road": vals}, dx, nb)["road"] * calibration.iri_gain
            )
    return x, out


UNDETERMINED_SD = 0.5
"""Relative standard deviation (from the fit's Jacobian) above which the drives do not
determine a parameter."""
PREDICT_R2_MIN = 0.9
"""Least R^2 of a drive predicted by the calibration fitted on the other drives (one drive:
its own R^2) below which :func:`calibrate_judged` refuses the calibration."""


@dataclasses.dataclass(frozen=True)
class Judgement:
    """What :func:`calibrate_judged` says of a calibration.

    Attributes
    ----------
    relative_sd : dict
        Per fitted parameter, its standard deviation over its value (from the Jacobian of the
        fit's residual, the residual's own variance; the phone's position and the offsets in
        m, not relative).
    held_at_prior : tuple of str
        Parameters that ended on a bound undetermined (relative sd above
        :data:`UNDETERMINED_SD`), held at the nominal car's value and the fit repeated.
    undetermined : tuple of str
        Fitted parameters the drives do not determine (relative sd above it), kept as fitted.
    predicted_r2 : tuple of float
        Per drive, R^2 of its recording predicted by the fit on the other drives (one drive:
        its own R^2).
    refused : str
        Why the calibration predicts badly ("" when it does not).
    """

    relative_sd: dict
    held_at_prior: tuple
    undetermined: tuple
    predicted_r2: tuple
    refused: str = ""


def _relative_sd(c: Calibration, drives, profile, dx, nominal: HalfCar, held, band) -> dict:
    """Per fitted parameter, its standard deviation from the Jacobian at the fit, relative to
    its value (``phone_ahead_of_mid`` in m)."""
    names = _fit_names(nominal, held)
    vals = dict(zip(names, _start(c.car, names)))
    vals["gain"] = c.gain
    x = np.array([vals[n] for n in names] + [0.0] * len(drives))
    scales = np.r_[np.maximum(np.abs(x[: len(names) - 1]), 0.1), 1.0, [0.1] * len(drives)]
    p = x / scales
    big = np.full(p.size, np.inf)
    preds = [_Predictor(d, profile, dx, o, nominal.wheelbase, band) for d, o in zip(drives, c.offsets_m)]  # fmt: skip
    jac = _jacobian(preds, p, (-big, big), names, scales, nominal)
    car, gain, shifts = _unpack(p, names, scales, nominal)
    res = np.concatenate([q.residual(car, gain, s) for q, s in zip(preds, shifts)])
    dof = max(res.size - p.size, 1)
    cov = np.linalg.pinv(jac.T @ jac) * float(res @ res) / dof
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))[: len(names)] * scales[: len(names)]
    return {
        n: float(s if n == "phone_ahead_of_mid" else s / max(abs(vals[n]), 1e-300))
        for n, s in zip(names, sd)
    }


def calibrate_judged(
    drives: list[Drive],
    profile,
    dx: float,
    nominal: HalfCar = halfcar.SEDAN,
    *,
    held: tuple = (),
    band_hz: tuple[float, float] | None = None,
) -> tuple[Calibration, Judgement]:
    """:func:`calibrate`, judged by what it determines and what it predicts.

    A parameter that ends on a bound and that the drives do not determine (its relative
    standard deviation above :data:`UNDETERMINED_SD`) is held at the nominal car's value and
    the fit repeated; a bound is no failure by itself. The calibration is refused (its
    :attr:`Judgement.refused` says why) when a drive is predicted by the fit on the others
    with R^2 below :data:`PREDICT_R2_MIN` (one drive: its own R^2).

    Parameters are :func:`calibrate`'s (``held``: the HalfCar fields the user gave).

    Returns
    -------
    calibration : Calibration
    judgement : Judgement
    """
    c = calibrate(drives, profile, dx, nominal, held=held, band_hz=band_hz)
    band = tuple(c.band_hz)
    base = nominal if (c.car.holder_hz is None) == (nominal.holder_hz is None) else nominal.replace(holder_hz=None)  # fmt: skip
    sd = _relative_sd(c, drives, profile, dx, base, held, band)
    hold = tuple(n for n in c.on_bound if sd.get(n, 0.0) > UNDETERMINED_SD)
    if hold:
        extra = tuple("x_phone" if n == "phone_ahead_of_mid" else n for n in hold)
        c = calibrate(drives, profile, dx, base, held=tuple(held) + extra, band_hz=band_hz,
                      offsets_m=list(c.offsets_m))  # fmt: skip
        held = tuple(held) + extra
        sd = _relative_sd(c, drives, profile, dx, base, held, band)
    undetermined = tuple(n for n, s in sd.items() if s > UNDETERMINED_SD and n != "gain")
    predicted = []
    if len(drives) == 1:
        predicted = [c.r2[0]]
    else:
        for i, d in enumerate(drives):
            rest = [k for k in range(len(drives)) if k != i]
            ci = calibrate([drives[k] for k in rest], profile, dx, base, held=held,
                           band_hz=band_hz, offsets_m=[c.offsets_m[k] for k in rest])  # fmt: skip
            q = _Predictor(d, profile, dx, c.offsets_m[i], base.wheelbase, band)
            res = q.residual(ci.car, ci.gain, 0.0)
            predicted.append(float(1.0 - np.sum(res**2)))
    refused = ""
    worst = int(np.argmin(predicted))
    if predicted[worst] < PREDICT_R2_MIN:
        how = "its own fit" if len(drives) == 1 else "the fit on the other drives"
        refused = (
            f"drive {worst} is predicted by {how} with R^2 {predicted[worst]:.3f} (below "
            f"{PREDICT_R2_MIN:g}): the calibration does not hold across the drives"
        )
    return c, Judgement(sd, hold, undetermined, tuple(predicted), refused)
