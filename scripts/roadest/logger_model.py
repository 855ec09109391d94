"""The data logger between the vehicle's response and the sensor noise.

docs/modules.md (roadest.logger_model) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from . import _checks
from .units import SENSOR_UNITS, SENSORS

UNITS = SENSOR_UNITS
"""Unit of each sensor, and so of its bias and quantum (a bias or a quantum may be given for
any of :data:`roadest.units.SENSORS`)."""
PHASES = ("zero", "causal")
MAX_ORDER = 10


def _check_grid(dt: float, rate_hz: float) -> tuple[float, float]:
    dt = _checks.positive("dt", dt)
    rate = _checks.positive("rate_hz", rate_hz)
    if rate * dt > 1.0 + 1e-9:
        raise ValueError(
            f"rate_hz must be in (0, {1.0 / dt:g}] Hz (at most the simulation's rate 1/dt: "
            f"a logger does not upsample), got {rate_hz!r}"
        )
    return dt, rate


def _check_filter(order: int, cutoff: float, phase: str) -> tuple[int, float, str]:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
        raise ValueError(f"antialias_order must be an integer in 1..{MAX_ORDER}, got {order!r}")
    if not 1 <= order <= MAX_ORDER:
        raise ValueError(f"antialias_order must be in 1..{MAX_ORDER}, got {order!r}")
    cutoff = _checks.positive("antialias_cutoff", cutoff, upper=0.5)
    if phase not in PHASES:
        raise ValueError(f"phase must be one of {', '.join(PHASES)}, got {phase!r}")
    return int(order), cutoff, phase


def logger_times(n: int, dt: float, rate_hz: float) -> np.ndarray:
    """The logger's sample times within a simulation of ``n`` steps, s.

    Parameters
    ----------
    n : int
        Number of points of the simulation grid ``t = i * dt``.
    dt : float
        Simulation time step, s.
    rate_hz : float
        Logger sample rate, Hz (<= 1/dt).

    Returns
    -------
    ndarray
        ``t_k = k / rate_hz`` for ``k = 0 .. K - 1``, every ``t_k <= (n - 1) dt``.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    dt, rate = _check_grid(dt, rate_hz)
    k = int(math.floor((n - 1) * dt * rate * (1 + 1e-12))) + 1
    return np.arange(k) / rate


def _decimation(dt: float, rate: float) -> int | None:
    q = round(1.0 / (rate * dt))
    return q if q >= 1 and abs(q * rate * dt - 1.0) < 1e-9 else None


def resample(signal: np.ndarray, dt: float, rate_hz: float) -> np.ndarray:
    """A signal of the simulation grid read at the logger's sample times, without a filter.

    Parameters
    ----------
    signal : ndarray
        Values at ``t = i * dt``, shape ``(n,)`` or ``(samples, n)``, any unit.
    dt : float
        Simulation time step, s.
    rate_hz : float
        Logger sample rate, Hz (<= 1/dt).

    Returns
    -------
    ndarray
        Values at :func:`logger_times`, shape ``(K,)`` or ``(samples, K)``: every q-th point
        when ``1 / (rate_hz dt) = q`` is an integer, else a not-a-knot cubic spline.
    """
    signal = _checks.finite_signal("signal", signal)
    dt, rate = _check_grid(dt, rate_hz)
    n = signal.shape[-1]
    t = logger_times(n, dt, rate)
    q = _decimation(dt, rate)
    if q is not None:
        return signal[..., ::q][..., : t.size].copy()
    if n < 4:
        raise ValueError(f"signal needs at least 4 points for the cubic spline, got {n}")
    import scipy.interpolate  # deferred: the workflow's config checks need none of scipy

    spline = scipy.interpolate.make_interp_spline(np.arange(n) * dt, signal, k=3, axis=-1)
    return spline(t)


def antialias_sos(dt: float, rate_hz: float, *, order: int = 4, cutoff: float = 0.4) -> np.ndarray:
    """Second-order sections of the anti-alias Butterworth low-pass on the simulation grid.

    Parameters
    ----------
    dt : float
        Simulation time step, s.
    rate_hz : float
        Logger sample rate, Hz (<= 1/dt).
    order : int
        Butterworth order N, 1 to 10.
    cutoff : float
        -3 dB frequency of one pass as a fraction of ``rate_hz``, in (0, 0.5]; it must also
        lie below the simulation's Nyquist frequency 0.5/dt.

    Returns
    -------
    ndarray
        ``sos`` array of shape ``(ceil(N / 2), 6)`` for ``scipy.signal.sosfilt``.
    """
    dt, rate = _check_grid(dt, rate_hz)
    order, cutoff, _ = _check_filter(order, cutoff, "zero")
    fc = cutoff * rate
    if fc >= 0.5 / dt * (1 - 1e-9):
        raise ValueError(
            f"antialias_cutoff * rate_hz = {fc:g} Hz must be below the simulation's Nyquist "
            f"frequency {0.5 / dt:g} Hz (lower antialias_cutoff or rate_hz)"
        )
    import scipy.signal  # deferred: ~1 s of start-up the workflow's config checks skip

    return scipy.signal.butter(order, fc, btype="low", output="sos", fs=1.0 / dt)


def antialias_response(
    f: np.ndarray,
    dt: float,
    rate_hz: float,
    *,
    order: int = 4,
    cutoff: float = 0.4,
    phase: str = "zero",
) -> np.ndarray:
    """Complex frequency response of the logger's anti-alias filter (``scipy.signal.sosfreqz``).

    Parameters
    ----------
    f : ndarray
        Frequencies, Hz.
    dt, rate_hz, order, cutoff :
        As in :func:`antialias_sos`.
    phase : {"zero", "causal"}
        ``"zero"``: ``|H|^2`` (real, the forwards-backwards filter); ``"causal"``: ``H``.

    Returns
    -------
    ndarray
        Response, shape of ``f`` (1 at 0 Hz).
    """
    order, cutoff, phase = _check_filter(order, cutoff, phase)
    sos = antialias_sos(dt, rate_hz, order=order, cutoff=cutoff)
    f = np.asarray(f, dtype=float)
    import scipy.signal

    _, h = scipy.signal.sosfreqz(sos, worN=np.ravel(f), fs=1.0 / dt)
    h = h.reshape(f.shape)
    return np.abs(h) ** 2 + 0j if phase == "zero" else h


def _check_offsets(name: str, values: Mapping | None, keys, positive: bool) -> dict:
    if values is None:
        return {}
    if not isinstance(values, Mapping):
        raise ValueError(f"{name} must be a mapping from sensor name to a number, got {values!r}")
    out = {}
    for key, value in values.items():
        if key not in SENSORS:
            raise ValueError(f"{name} keys must be among {', '.join(SENSORS)}, got {key!r}")
        if key not in keys:
            raise ValueError(f"{name}[{key!r}] is given but signals has no {key!r}")
        try:
            v = float(value)
        except (TypeError, ValueError):
            v = math.nan
        if isinstance(value, bool) or not math.isfinite(v) or (positive and v <= 0):
            what = "a finite number > 0" if positive else "a finite number"
            raise ValueError(f"{name}[{key!r}] must be {what} ({UNITS[key]}), got {value!r}")
        out[key] = v
    return out


def check_settings(
    dt: float,
    sensors,
    *,
    rate_hz: float | None = None,
    antialias_order: int = 4,
    antialias_cutoff: float = 0.4,
    phase: str = "zero",
    bias: Mapping[str, float] | None = None,
    quantum: Mapping[str, float] | None = None,
) -> tuple:
    """Check a logger's settings (those of :func:`record`) for recording ``sensors`` from a
    simulation at step ``dt`` (s), without recording anything; ``ValueError`` as
    :func:`record` raises it.

    Returns
    -------
    tuple
        The checked ``(dt, (order, cutoff, phase), bias, quantum, rate_hz)``: the offsets as
        dicts of floats, ``rate_hz`` None for the ideal recorder.
    """
    dt = _checks.positive("dt", dt)
    filt = _check_filter(antialias_order, antialias_cutoff, phase)
    offsets = _check_offsets("bias", bias, tuple(sensors), positive=False)
    steps = _check_offsets("quantum", quantum, tuple(sensors), positive=True)
    rate = None if rate_hz is None else _check_grid(dt, rate_hz)[1]
    return dt, filt, offsets, steps, rate


def record(
    signals: Mapping[str, np.ndarray],
    dt: float,
    *,
    rate_hz: float | None = None,
    antialias_order: int = 4,
    antialias_cutoff: float = 0.4,
    phase: str = "zero",
    bias: Mapping[str, float] | None = None,
    quantum: Mapping[str, float] | None = None,
) -> tuple[dict[str, np.ndarray], float]:
    """What a data logger records of clean vehicle responses (see the module docstring).

    Parameters
    ----------
    signals : mapping
        Sensor name -> clean signal on the simulation grid ``t = i * dt``, each of the same
        shape ``(n,)`` or ``(samples, n)`` (e.g. ``Response.sensors()``).
    dt : float
        Simulation time step, s.
    rate_hz : float, optional
        Logger sample rate, Hz, in (0, 1/dt]. None (default): the logger records the
        simulation grid itself, with no anti-alias filter (the paper's ideal recorder).
    antialias_order : int
        Butterworth order, 1 to 10.
    antialias_cutoff : float
        Cut-off of the filter (-3 dB of one pass) as a fraction of ``rate_hz``, (0, 0.5].
    phase : {"zero", "causal"}
        Forwards-backwards (zero phase, no delay) or one causal pass (with its delay).
    bias : mapping, optional
        Sensor -> constant offset in the sensor's unit (:data:`UNITS`); keys among
        :data:`SENSORS`.
    quantum : mapping, optional
        Sensor -> converter step in the sensor's unit (> 0): each sample is rounded to the
        nearest multiple (ties to even); the error is within half a step.

    Returns
    -------
    recorded : dict
        Sensor -> recorded signal at :func:`logger_times`, shape ``(K,)`` or ``(samples, K)``.
    dt_logger : float
        The logger's time step ``1 / rate_hz`` (``dt`` when ``rate_hz`` is None), s.
    """
    if not isinstance(signals, Mapping) or not signals:
        raise ValueError("signals must be a non-empty mapping from sensor name to an array")
    arrays = {k: _checks.finite_signal(f"signals[{k!r}]", v) for k, v in signals.items()}
    shapes = {v.shape for v in arrays.values()}
    if len(shapes) > 1:
        raise ValueError(f"signals must all have the same shape, got {sorted(shapes)}")
    dt, (order, cutoff, phase), offsets, steps, rate = check_settings(
        dt, arrays, rate_hz=rate_hz, antialias_order=antialias_order,
        antialias_cutoff=antialias_cutoff, phase=phase, bias=bias, quantum=quantum,
    )  # fmt: skip
    if rate is None:
        out, dt_out = {k: v.copy() for k, v in arrays.items()}, dt
    else:
        import scipy.signal

        sos = antialias_sos(dt, rate, order=order, cutoff=cutoff)
        n = next(iter(shapes))[-1]
        # Odd extension over several of the filter's time constants: the ends see no
        # start-up transient (a ramp is kept to 1e-13 up to the ends).
        padlen = int(math.ceil(3 * order / (cutoff * rate * dt)))
        out = {}
        for k, x in arrays.items():
            if phase == "zero":
                y = scipy.signal.sosfiltfilt(sos, x, axis=-1, padlen=min(n - 1, padlen))
            else:
                zi = scipy.signal.sosfilt_zi(sos)
                zi = zi.reshape(zi.shape[:1] + (1,) * (x.ndim - 1) + (2,)) * x[None, ..., :1]
                y, _ = scipy.signal.sosfilt(sos, x, axis=-1, zi=zi)
            out[k] = resample(y, dt, rate)
        dt_out = 1.0 / rate
    for k, b in offsets.items():
        out[k] = out[k] + b
    for k, q in steps.items():
        out[k] = q * np.round(out[k] / q)
    return out, dt_out
