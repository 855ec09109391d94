"""Quarter-car of the paper (eq. 2.1, Table 1) and the real car around it.

docs/modules.md (roadest.vehicle) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _checks

FIELDS = ("m1", "m2", "k1", "k2", "c1")
"""The paper's parameters: required by :class:`QuarterCar`, the linear car without tyre damping."""
OPTIONAL_FIELDS = ("c2", "damper_ratio", "k3", "bump_stop_m", "k_bump", "lift_off")
"""Parameters beyond the paper, each with a default that keeps the paper's car."""
ALL_FIELDS = FIELDS + OPTIONAL_FIELDS
DEFAULTS = {
    "c2": 0.0,
    "damper_ratio": 1.0,
    "k3": 0.0,
    "bump_stop_m": math.inf,
    "k_bump": 0.0,
    "lift_off": False,
}
"""Default of each optional field (the paper's car)."""
UNITS = {
    "m1": "kg",
    "m2": "kg",
    "k1": "N/m",
    "k2": "N/m",
    "c1": "N s/m",
    "c2": "N s/m",
    "damper_ratio": "1",
    "k3": "N/m^3",
    "bump_stop_m": "m",
    "k_bump": "N/m",
    "lift_off": "bool",
}
G = 9.81
"""Gravitational acceleration, m/s^2 (sets the static tyre load for lift-off)."""


def _nonnegative_array(name: str, value) -> np.ndarray | float:
    return _checks.per_sample_array(
        name,
        value,
        lambda a: np.isfinite(a) & (a >= 0),
        "finite and >= 0 (allowed range [0, inf))",
    )


def _clearance_array(name: str, value) -> np.ndarray | float:
    return _checks.per_sample_array(
        name,
        value,
        lambda a: ~np.isnan(a) & (a > 0),
        "> 0 m (allowed range (0, inf], inf = no bump stop)",
    )


def _bool_array(name: str, value) -> np.ndarray | bool:
    arr = np.asarray(value)
    if arr.dtype != bool or arr.ndim > 1 or arr.size == 0:
        raise ValueError(f"{name} must be a bool or a 1-D array of per-sample bools, got {value!r}")
    return bool(arr) if arr.ndim == 0 else arr


_CHECKS = {
    **{f: _checks.positive_array for f in FIELDS},
    "c2": _nonnegative_array,
    "damper_ratio": _checks.positive_array,
    "k3": _nonnegative_array,
    "bump_stop_m": _clearance_array,
    "k_bump": _nonnegative_array,
    "lift_off": _bool_array,
}


@dataclasses.dataclass(frozen=True)
class QuarterCar:
    """Quarter-car parameters, SI units; each a scalar or a 1-D array of per-sample values.

    Attributes
    ----------
    m1 : float or ndarray
        Sprung mass, kg.
    m2 : float or ndarray
        Unsprung mass, kg.
    k1 : float or ndarray
        Suspension stiffness at the ride height, N/m.
    k2 : float or ndarray
        Tyre stiffness, N/m.
    c1 : float or ndarray
        Suspension damping, N s/m: the mean of the compression and rebound coefficients.
    c2 : float or ndarray
        Tyre damping, N s/m (>= 0; default 0, the paper's tyre).
    damper_ratio : float or ndarray
        Rebound over compression damping (> 0; default 1, a symmetric damper); compression is
        ``2 c1 / (1 + ratio)``, rebound ``2 c1 ratio / (1 + ratio)``.
    k3 : float or ndarray
        Cubic spring coefficient, N/m^3 (>= 0; spring force ``k1 d + k3 d^3``; default 0).
    bump_stop_m : float or ndarray
        Clearance from the ride height to the bump and rebound stops, m (> 0; default inf,
        no stops).
    k_bump : float or ndarray
        Extra stiffness beyond the clearance, N/m (>= 0; must be > 0 where ``bump_stop_m`` is
        finite; ignored where it is inf).
    lift_off : bool or ndarray of bool
        The tyre cannot pull the wheel down (default False: a tyre glued to the road).
    """

    m1: float | np.ndarray
    m2: float | np.ndarray
    k1: float | np.ndarray
    k2: float | np.ndarray
    c1: float | np.ndarray
    c2: float | np.ndarray = DEFAULTS["c2"]
    damper_ratio: float | np.ndarray = DEFAULTS["damper_ratio"]
    k3: float | np.ndarray = DEFAULTS["k3"]
    bump_stop_m: float | np.ndarray = DEFAULTS["bump_stop_m"]
    k_bump: float | np.ndarray = DEFAULTS["k_bump"]
    lift_off: bool | np.ndarray = DEFAULTS["lift_off"]

    def __post_init__(self) -> None:
        sizes = set()
        for name in ALL_FIELDS:
            value = _CHECKS[name](name, getattr(self, name))
            object.__setattr__(self, name, value)
            if np.ndim(value) == 1:
                sizes.add(np.size(value))
        if len(sizes) > 1:
            raise ValueError(
                f"per-sample vehicle parameters must all have the same length, got lengths {sorted(sizes)}"
            )
        stop = np.isfinite(self.bump_stop_m) & (np.asarray(self.k_bump) == 0)
        if np.any(stop):
            raise ValueError(
                "k_bump must be > 0 N/m where bump_stop_m is finite (a bump stop needs a "
                f"stiffness), got k_bump = 0 with bump_stop_m = {np.asarray(self.bump_stop_m)[stop].ravel()[:3].tolist()}"
            )

    @property
    def n_samples(self) -> int | None:
        """Number of per-sample values, or None when every field is a scalar."""
        sizes = [np.size(getattr(self, f)) for f in ALL_FIELDS if np.ndim(getattr(self, f)) == 1]
        return sizes[0] if sizes else None

    @property
    def compression_damping(self) -> float | np.ndarray:
        """Damping coefficient in compression (d' < 0), N s/m: ``2 c1 / (1 + ratio)``."""
        return 2.0 * self.c1 / (1.0 + self.damper_ratio)

    @property
    def rebound_damping(self) -> float | np.ndarray:
        """Damping coefficient in rebound (extension, d' > 0), N s/m."""
        return 2.0 * self.c1 * self.damper_ratio / (1.0 + self.damper_ratio)

    def linear_samples(self) -> bool | np.ndarray:
        """Per sample (or for a scalar car): True where the car is linear (see :attr:`is_linear`)."""
        return (
            (np.asarray(self.damper_ratio) == 1.0)
            & (np.asarray(self.k3) == 0.0)
            & ~(np.isfinite(self.bump_stop_m) & (np.asarray(self.k_bump) > 0))
            & ~np.asarray(self.lift_off)
        )

    @property
    def is_linear(self) -> bool:
        """True when every sample is linear: a symmetric damper, no cubic spring, no bump
        stop and no lift-off (tyre damping ``c2`` keeps the car linear)."""
        return bool(np.all(self.linear_samples()))

    def linearised(self) -> QuarterCar:
        """The linear car about rest: spring rate k1, stops and lift-off inactive, the
        asymmetric damper replaced by the mean c1 of its one-sided slopes (c2 kept)."""
        return QuarterCar(**{f: getattr(self, f) for f in FIELDS}, c2=self.c2)

    def as_dict(self) -> dict:
        """Every field as a dict (arrays kept as arrays): ``QuarterCar(**car.as_dict())``
        rebuilds the car."""
        return {f: getattr(self, f) for f in ALL_FIELDS}

    def replace(self, **changes) -> QuarterCar:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def take(self, rows) -> QuarterCar:
        """The cars of some samples (``rows``: a slice or index array); scalar fields are kept."""
        return dataclasses.replace(
            self, **{f: np.asarray(v)[rows] for f, v in self.as_dict().items() if np.ndim(v) == 1}
        )

    def natural_frequencies(self) -> tuple[np.ndarray, np.ndarray]:
        """Undamped body and wheel-hop natural frequencies, Hz (eigenvalues of M^-1 K)."""
        m1, m2, k1, k2 = (
            np.asarray(getattr(self, f), dtype=float) for f in ("m1", "m2", "k1", "k2")
        )
        tr = k1 / m1 + (k1 + k2) / m2
        det = k1 * k2 / (m1 * m2)
        disc = np.sqrt(tr**2 - 4 * det)
        return np.sqrt((tr - disc) / 2) / (2 * np.pi), np.sqrt((tr + disc) / 2) / (2 * np.pi)


PAPER_CAR = QuarterCar(m1=372.0, m2=59.0, k1=36540.0, k2=242000.0, c1=3300.0)
"""The quarter-car of the paper's Table 1 (from Fauriat et al., 2016)."""

PHYSICAL_RANGES = {
    "body_frequency_hz": (0.5, 3.5),
    "damping_ratio": (0.1, 2.0),
    "m1_over_nominal": (1.0 / 3.0, 2.0),
}
"""Where an identified car must lie to be a car, each ``(low, high)``; units in the keys.

- ``body_frequency_hz``: ``sqrt(k1 / m1) / (2 pi)``, Hz. Passenger cars ride at 1 to 1.5 Hz
  (Gillespie, *Fundamentals of Vehicle Dynamics*, SAE 1992, ch. 5), down to about 0.5 Hz for
  soft luxury cars; sedan racing cars 1.5 to 2 Hz and high-downforce racing cars 3 to 5 Hz
  (Milliken and Milliken, *Race Car Vehicle Dynamics*, SAE 1995). 0.5 to 3.5 Hz holds every
  road vehicle a profile is estimated with, and the paper's study (+-60 % on m1 and k1
  around 1.58 Hz: 0.79 to 3.15 Hz).
- ``damping_ratio``: ``c1 / (2 sqrt(k1 m1))``. Passenger cars 0.2 to 0.4 (Gillespie), racing
  cars about 0.65 to 0.7 (Milliken); above 1 the body is overdamped, which no car is built
  for. The upper end 2 is set by the paper's study, not by cars: its +-60 % on m1, k1 and c1
  around 0.45 draws 0.11 to 1.77 (1 in 8 of the corner cars of +-60 % is above 1.5), and a
  bound inside the study's cars would take the road-free fit of those cars for a failure.
- ``m1_over_nominal``: the identified sprung mass over the nominal (the user's) car's. A
  quarter of a passenger car's body weighs about 180 kg (a 900 kg city car) to 650 kg (a
  2.7 t SUV), 0.5 to 1.75 times the paper's 372 kg; the paper's study draws 0.4 to 1.6 times
  it, and the identification scatters m1 by 5 to 10 % rms around the truth: 1/3 to 2.
"""


@dataclasses.dataclass(frozen=True)
class Response:
    """Vehicle response on the time grid ``t = i * dt``; arrays of the road's shape.

    Attributes
    ----------
    x1, x2 : ndarray
        Sprung and unsprung displacement, m.
    v1, v2 : ndarray
        Velocities, m/s.
    a1, a2 : ndarray
        Accelerations, m/s^2.
    dt : float
        Time step, s.
    """

    x1: np.ndarray
    x2: np.ndarray
    v1: np.ndarray
    v2: np.ndarray
    a1: np.ndarray
    a2: np.ndarray
    dt: float

    @property
    def deflection(self) -> np.ndarray:
        """Suspension travel x1 - x2, m."""
        return self.x1 - self.x2

    def sensors(self) -> dict[str, np.ndarray]:
        """What a real vehicle records: ``{"a1", "a2", "deflection"}``."""
        return {"a1": self.a1, "a2": self.a2, "deflection": self.deflection}


def max_stable_dt(car: QuarterCar) -> float:
    """Largest dt (s) that keeps the wheel-hop mode resolved: a tenth of its period.

    Newmark's average-acceleration scheme is unconditionally stable, but its period error
    grows as ``(omega dt)^2 / 12``; a tenth of the shortest period keeps it under 3 %.
    """
    _, f_hop = car.natural_frequencies()
    return float(0.1 / np.max(f_hop))


def road_velocity(road: np.ndarray, dt: float) -> np.ndarray:
    """Road velocity under the tyre at the grid times, m/s: ``numpy.gradient`` of the road.

    At an interior point this is the mean of the slopes of the piecewise-linear road on the
    two sides of the point (second-order central difference); at the ends, the slope of the
    first or last interval.

    Parameters
    ----------
    road : ndarray
        Road elevation on the time grid ``t = i * dt``, m, shape ``(n,)`` or ``(samples, n)``.
    dt : float
        Time step, s.
    """
    road = _checks.finite_signal("road", road)
    return np.gradient(road, _checks.positive("dt", dt), axis=-1)


_BLOCK = 64  # time steps per block of the Newmark loop (keeps the transposed copy in cache)


def _per_sample(value, n_samples: int | None) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    return arr if n_samples is None else np.broadcast_to(arr, (n_samples,))


def _newmark_matrices(
    car: QuarterCar, dt: float, beta: float, gamma: float, n_rows: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One Newmark step as ``z[i+1] = phi z[i] + gam r[i+1] + gam_v u[i+1]``,
    z = [x1, x2, v1, v2, a1, a2], r the road and u its velocity.

    The step is the textbook algorithm (effective stiffness, effective load, then the
    acceleration and velocity updates) with the damping matrix ``[[c1, -c1], [-c1, c1 +
    c2]]`` and the tyre load ``k2 r + c2 u``; applied to the unit states, a unit road and a
    unit road velocity it gives ``phi`` (samples, 6, 6), ``gam`` and ``gam_v`` (samples, 6),
    so the time loop is one batched matrix product per step.
    """
    m1, m2, k1, k2, c1, c2 = (
        _per_sample(getattr(car, f), car.n_samples)[..., None, None]
        if car.n_samples
        else float(getattr(car, f))
        for f in FIELDS + ("c2",)
    )
    a0, a1c = 1.0 / (beta * dt**2), gamma / (beta * dt)
    a2c, a3c = 1.0 / (beta * dt), 1.0 / (2.0 * beta) - 1.0
    a4c, a5c = gamma / beta - 1.0, dt * (gamma / (2.0 * beta) - 1.0)
    # Effective stiffness K^ = K + gamma/(beta dt) C + 1/(beta dt^2) M and its inverse.
    h11 = k1 + a1c * c1 + a0 * m1
    h12 = -(k1 + a1c * c1)
    h22 = k1 + k2 + a1c * (c1 + c2) + a0 * m2
    det = h11 * h22 - h12 * h12
    i11, i12, i22 = h22 / det, -h12 / det, h11 / det

    def step(z: np.ndarray, r: np.ndarray, u: np.ndarray) -> np.ndarray:
        x1, x2, v1, v2, acc1, acc2 = (z[:, j : j + 1, :] for j in range(6))
        dv = a1c * (x1 - x2) + a4c * (v1 - v2) + a5c * (acc1 - acc2)
        dv2 = a1c * x2 + a4c * v2 + a5c * acc2
        f1 = m1 * (a0 * x1 + a2c * v1 + a3c * acc1) + c1 * dv
        f2 = m2 * (a0 * x2 + a2c * v2 + a3c * acc2) - c1 * dv + c2 * dv2 + k2 * r + c2 * u
        nx1, nx2 = i11 * f1 + i12 * f2, i12 * f1 + i22 * f2
        nacc1 = a0 * (nx1 - x1) - a2c * v1 - a3c * acc1
        nacc2 = a0 * (nx2 - x2) - a2c * v2 - a3c * acc2
        nv1 = v1 + dt * ((1.0 - gamma) * acc1 + gamma * nacc1)
        nv2 = v2 + dt * ((1.0 - gamma) * acc2 + gamma * nacc2)
        return np.concatenate([nx1, nx2, nv1, nv2, nacc1, nacc2], axis=1)

    eye = np.broadcast_to(np.eye(6), (n_rows, 6, 6))
    zero_in, one_in = np.zeros((n_rows, 1, 1)), np.ones((n_rows, 1, 1))
    phi = step(eye, np.zeros((n_rows, 1, 6)), np.zeros((n_rows, 1, 6)))
    gam = step(np.zeros((n_rows, 6, 1)), one_in, zero_in)[:, :, 0]
    gam_v = step(np.zeros((n_rows, 6, 1)), zero_in, one_in)[:, :, 0]
    return phi, gam, gam_v


def _newmark(
    car: QuarterCar, rows: np.ndarray, dt: float, beta: float, gamma: float
) -> dict[str, np.ndarray]:
    """Newmark integration of a linear car over ``rows`` (samples, n); states (samples, n)."""
    n_rows, n = rows.shape
    phi, gam, gam_v = _newmark_matrices(car, dt, beta, gamma, n_rows)
    damped_tyre = bool(np.any(np.asarray(car.c2) > 0))
    if damped_tyre:
        u = road_velocity(rows, dt)
    # State z = [x1, x2, v1, v2, a1, a2]; start at rest in equilibrium on the first road height.
    states = np.empty((6, n_rows, n))
    z = np.zeros((n_rows, 6, 1))
    z[:, :2, 0] = rows[:, :1]
    if damped_tyre:  # the tyre damper's force on the resting wheel: a consistent a2[0]
        z[:, 5, 0] = _per_sample(car.c2, n_rows) * u[:, 0] / _per_sample(car.m2, n_rows)
    block = np.empty((_BLOCK + 1, n_rows, 6, 1))
    block[0] = z
    for i0 in range(1, n, _BLOCK):
        i1 = min(i0 + _BLOCK, n)
        drive = gam[None, :, :, None] * rows[:, i0:i1].T[:, :, None, None]
        if damped_tyre:
            drive = drive + gam_v[None, :, :, None] * u[:, i0:i1].T[:, :, None, None]
        for k in range(i1 - i0):
            np.matmul(phi, block[k], out=block[k + 1])
            block[k + 1] += drive[k]
        for j in range(6):
            states[j, :, i0:i1] = block[1 : i1 - i0 + 1, :, j, 0].T
        block[0] = block[i1 - i0]
    states[:, :, 0] = z[:, :, 0].T
    return dict(zip(("x1", "x2", "v1", "v2", "a1", "a2"), states))


_RK4_H_LAMBDA = 0.25
"""Largest ``h |lambda|`` of a Runge-Kutta sub-step (RK4 is stable up to about 2.8; at 0.25
its relative error per step is ~1e-5 on the stiffest mode)."""


def _rk4_substeps(car: QuarterCar, dt: float, n_rows: int) -> np.ndarray:
    """Runge-Kutta sub-steps per time step for each row: enough that ``h |lambda| <=``
    :data:`_RK4_H_LAMBDA` for the stiffest linear regime of the car (the spring plus the
    bump stop, the larger damping coefficient, the tyre in contact).

    The cubic spring's tangent rate ``3 k3 d^2`` is not known in advance and is not counted:
    keep it well below ``k2`` (or pass a smaller ``dt``)."""
    p = {f: _per_sample(getattr(car, f), n_rows) for f in ("m1", "m2", "k1", "k2", "c2")}
    stop = np.isfinite(_per_sample(car.bump_stop_m, n_rows))
    k = p["k1"] + np.where(stop, _per_sample(car.k_bump, n_rows), 0.0)
    c = np.maximum(
        _per_sample(car.compression_damping, n_rows), _per_sample(car.rebound_damping, n_rows)
    )
    m1, m2, k2, c2 = p["m1"], p["m2"], p["k2"], p["c2"]
    jac = np.zeros((n_rows, 4, 4))
    jac[:, 0, 2] = jac[:, 1, 3] = 1.0
    jac[:, 2] = np.stack([-k / m1, k / m1, -c / m1, c / m1], axis=-1)
    jac[:, 3] = np.stack([k / m2, -(k + k2) / m2, c / m2, -(c + c2) / m2], axis=-1)
    rho = np.max(np.abs(np.linalg.eigvals(jac)), axis=-1)
    return np.maximum(1, np.ceil(rho * dt / _RK4_H_LAMBDA)).astype(np.int64)


def _nonlinear_params(car: QuarterCar, n_rows: int) -> dict[str, np.ndarray]:
    """Per-row coefficients of the equations of motion (module docstring), shape (rows,)."""

    def row(value) -> np.ndarray:
        return np.ascontiguousarray(_per_sample(value, n_rows), dtype=float)

    m1, m2 = row(car.m1), row(car.m2)
    stop = row(car.bump_stop_m)
    lift = np.broadcast_to(np.asarray(car.lift_off), (n_rows,))
    return {
        "k1": row(car.k1),
        "k2": row(car.k2),
        "c2": row(car.c2),
        "k3": row(car.k3),
        "cc": row(car.compression_damping),
        "cd": row(car.rebound_damping) - row(car.compression_damping),
        "stop": stop,
        "kb": np.where(np.isfinite(stop), row(car.k_bump), 0.0),
        "floor": np.where(lift, -(m1 + m2) * G, -np.inf),  # lowest tyre force Ft, N
        "im2": 1.0 / m2,
        "nim1": -1.0 / m1,
    }


def _forces(p: dict, d, x2, w, v2, r, rd) -> tuple[np.ndarray, np.ndarray]:
    """Suspension force Fs + Fd (N, on the wheel; minus it on the body) and tyre force Ft (N),
    arrays broadcast against the parameters ``p`` (rows,) along the leading axis."""
    e = (slice(None),) + (None,) * (np.ndim(d) - 1)
    q = {k: v[e] for k, v in p.items()}
    f = q["k1"] * d + q["cc"] * w + q["cd"] * np.maximum(w, 0.0) + q["k3"] * d**3
    f = f + q["kb"] * (d - np.minimum(np.maximum(d, -q["stop"]), q["stop"]))
    ft = np.maximum(q["k2"] * (r - x2) + q["c2"] * (rd - v2), q["floor"])
    return f, ft


def _rk4(car: QuarterCar, rows: np.ndarray, dt: float, n_sub: int) -> dict[str, np.ndarray]:
    """Classical Runge-Kutta integration of the (nonlinear) car over ``rows`` (samples, n).

    State [d, x2, w, v2] (travel, wheel displacement, their velocities), from rest in
    equilibrium on the first road height. Within a time step the road is the straight line
    between its grid values (its velocity the constant slope), split into ``n_sub`` equal
    sub-steps. Only the nonlinear terms some row uses are evaluated; a row without one adds
    exact zeros, so each row's numbers do not depend on the other rows. The loop works on
    rows of preallocated buffers (forces per unit wheel mass) to keep numpy's per-call
    overhead, which dominates for blocks of tens of samples, low.

    One function on purpose (over 80 lines): the stages' closures and the time loop share
    those buffers, which a split would hand through every call of the inner loop.
    """
    n_rows, n = rows.shape
    p = _nonlinear_params(car, n_rows)
    use_cd, use_k3, use_kb, use_c2, use_floor = (
        bool(np.any(p["cd"] != 0)),
        bool(np.any(p["k3"] > 0)),
        bool(np.any(p["kb"] > 0)),
        bool(np.any(p["c2"] > 0)),
        bool(np.any(np.isfinite(p["floor"]))),
    )
    # Coefficients per unit wheel mass: f = (Fs + Fd) / m2, g = Ft / m2.
    k1, k2, c2, k3, cc, cd, kb, floor = (
        p[k] * p["im2"] for k in ("k1", "k2", "c2", "k3", "cc", "cd", "kb", "floor")
    )
    hi = p["stop"]
    lo = -hi
    ratio = p["nim1"] / p["im2"]  # -m2 / m1
    rt = np.ascontiguousarray(rows.T)
    dr = np.diff(rt, axis=0)
    slope = dr / dt
    f, t = np.empty(n_rows), np.empty(n_rows)
    mul, add, sub, vmax, vmin = np.multiply, np.add, np.subtract, np.maximum, np.minimum

    def stage(b: np.ndarray):
        # b = [d, x2, w, v2, w', a2]; the returned function fills b[4:] from b[:4].
        d, x2, w, v2, wd, a2 = b

        def accelerations(r: np.ndarray, rd: np.ndarray) -> None:
            mul(k1, d, out=f)
            mul(cc, w, out=t)
            f.__iadd__(t)
            if use_cd:
                vmax(w, 0.0, out=t)
                t.__imul__(cd)
                f.__iadd__(t)
            if use_k3:
                mul(d, d, out=t)
                t.__imul__(d)
                t.__imul__(k3)
                f.__iadd__(t)
            if use_kb:
                vmax(d, lo, out=t)
                vmin(t, hi, out=t)
                sub(d, t, out=t)
                t.__imul__(kb)
                f.__iadd__(t)
            sub(r, x2, out=a2)
            a2.__imul__(k2)
            if use_c2:
                sub(rd, v2, out=t)
                t.__imul__(c2)
                a2.__iadd__(t)
            if use_floor:
                vmax(a2, floor, out=a2)
            a2.__iadd__(f)
            mul(f, ratio, out=wd)
            wd.__isub__(a2)

        return accelerations, b[:4], b[2:]

    (acc1, z, k_1), (acc2, z2, k_2), (acc3, z3, k_3), (acc4, z4, k_4) = (
        stage(np.empty((6, n_rows))) for _ in range(4)
    )  # the state z lives in the first stage's buffer
    z[:] = 0.0
    z[1] = rt[0]
    out = np.empty((n, 4, n_rows))
    out[0] = z
    s = np.empty((4, n_rows))
    h = dt / n_sub
    half, sixth = 0.5 * h, h / 6.0
    fractions = np.arange(n_sub + 1) / n_sub
    mids = (np.arange(n_sub) + 0.5) / n_sub
    rmid = rt[:-1] + mids[0] * dr if n_sub == 1 else None
    for i in range(n - 1):
        r0, dri, rd = rt[i], dr[i], slope[i]
        for j in range(n_sub):
            ra = r0 + fractions[j] * dri if j else r0
            rm = rmid[i] if n_sub == 1 else r0 + mids[j] * dri
            rb = r0 + fractions[j + 1] * dri if j + 1 < n_sub else rt[i + 1]
            acc1(ra, rd)
            mul(k_1, half, out=z2)
            z2.__iadd__(z)
            acc2(rm, rd)
            mul(k_2, half, out=z3)
            z3.__iadd__(z)
            acc3(rm, rd)
            mul(k_3, h, out=z4)
            z4.__iadd__(z)
            acc4(rb, rd)
            add(k_2, k_3, out=s)
            s.__imul__(2.0)
            s.__iadd__(k_1)
            s.__iadd__(k_4)
            s.__imul__(sixth)
            z.__iadd__(s)
        out[i + 1] = z
    d, x2, w, v2 = (np.ascontiguousarray(out[:, j, :].T) for j in range(4))
    del out
    fs, ft = _forces(p, d, x2, w, v2, rows, road_velocity(rows, dt))
    a2 = (fs + ft) * p["im2"][:, None]
    a1 = fs * p["nim1"][:, None]
    return {"x1": d + x2, "x2": x2, "v1": w + v2, "v2": v2, "a1": a1, "a2": a2}


def simulate(
    car: QuarterCar, road: np.ndarray, dt: float, *, beta: float = 0.25, gamma: float = 0.5
) -> Response:
    """Integrate the quarter-car over a road: Newmark for the linear car, Runge-Kutta else.

    Parameters
    ----------
    car : QuarterCar
        Vehicle; per-sample fields (shape ``(samples,)``) need a 2-D road of ``samples`` rows.
    road : ndarray
        Road elevation under the tyre on the time grid, m, shape ``(n,)`` or ``(samples, n)``
        (see :func:`road_to_time`).
    dt : float
        Time step, s (> 0, at most a tenth of the wheel-hop period, see :func:`max_stable_dt`).
    beta, gamma : float
        Newmark parameters of the linear car; the default (1/4, 1/2) is the unconditionally
        stable average-acceleration scheme, equal to the bilinear (Tustin) transform. Not
        used for a nonlinear sample.

    Returns
    -------
    Response
        Displacements, velocities and accelerations of both masses, shape of ``road``.

    Notes
    -----
    The vehicle starts at rest in static equilibrium on the first road height
    (``x1 = x2 = road[..., 0]``), so a road that starts at zero starts from the zero state.

    - A linear sample (:attr:`QuarterCar.is_linear`) is integrated with Newmark's method,
      exactly as the paper's car always was. With tyre damping ``c2`` the tyre's load is
      ``k2 r + c2 u`` with ``u`` = :func:`road_velocity` (the mean of the road's slopes on the
      two sides of each grid point); Newmark then equals the bilinear transform of the
      two-input model of :func:`state_space` (``road_velocity=True``) fed with ``[r, u]``.
      With ``c2 = 0`` the numbers are those of the paper's model, unchanged.
    - A nonlinear sample is integrated with the classical fourth-order Runge-Kutta method,
      the road a straight line within each step (its velocity the slope), with enough
      sub-steps that the stiffest linear regime stays accurate (one at dt = 1 ms for
      passenger cars). The accelerations reported at the grid times are those of the
      equations of motion at the grid states, with the road velocity of
      :func:`road_velocity`.
    - Samples are independent: each sample's numbers do not depend on the others in the call.
    """
    road = _checks.finite_signal("road", road)
    dt = _checks.positive("dt", dt)
    limit = max_stable_dt(car)
    if dt > limit:
        raise ValueError(
            f"dt must be <= {limit:.3g} s (a tenth of the wheel-hop period) for this car, got {dt}"
        )
    ns = car.n_samples
    if ns is not None and (road.ndim != 2 or road.shape[0] != ns):
        raise ValueError(
            f"car has {ns} per-sample values, so road must have shape ({ns}, n); got {road.shape}"
        )
    rows = road if road.ndim == 2 else road[None, :]
    n_rows = rows.shape[0]
    linear = np.broadcast_to(car.linear_samples(), (n_rows,))
    if np.all(linear):
        out = _newmark(car, rows, dt, beta, gamma)
    else:
        out = {k: np.empty(rows.shape) for k in ("x1", "x2", "v1", "v2", "a1", "a2")}
        n_sub = _rk4_substeps(car, dt, n_rows)
        groups = [(linear, None)] + [(~linear & (n_sub == m), int(m)) for m in np.unique(n_sub)]
        for mask, m in groups:
            if not np.any(mask):
                continue
            idx = np.flatnonzero(mask)
            part = car.take(idx) if ns is not None else car
            if m is None:
                res = _newmark(part, rows[idx], dt, beta, gamma)
            else:
                res = _rk4(part, rows[idx], dt, m)
            for k, v in res.items():
                out[k][idx] = v
    if road.ndim == 1:
        out = {k: v[0] for k, v in out.items()}
    return Response(dt=dt, **out)


def state_space(
    car: QuarterCar, *, road_velocity: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Continuous state-space model of a scalar car, input the road elevation (m).

    State ``[x1, x2, v1, v2]``; outputs ``[a1, a2, deflection, x1, x2]``.

    Parameters
    ----------
    car : QuarterCar
        Vehicle with scalar fields. A nonlinear car is described by its linearisation about
        rest (:meth:`QuarterCar.linearised`: the spring rate k1, stops and lift-off
        inactive, the mean damping c1).
    road_velocity : bool
        If True the inputs are ``[r, r']`` (m, m/s) and ``B``, ``D`` have two columns; needed
        for a car with tyre damping ``c2 > 0``, whose wheel feels the road velocity (and whose
        ``a2`` has a direct term ``c2 r' / m2``).

    Returns
    -------
    A, B, C, D : ndarray
        Matrices for ``scipy.signal.lsim`` / ``StateSpace``.
    """
    if car.n_samples is not None:
        raise ValueError("state_space needs a car with scalar parameters")
    m1, m2, k1, k2, c1, c2 = (float(getattr(car, f)) for f in FIELDS + ("c2",))
    if c2 > 0 and not road_velocity:
        raise ValueError(
            f"state_space: a car with tyre damping (c2 = {c2:g} N s/m > 0) needs the road "
            "velocity as a second input: pass road_velocity=True"
        )
    acc = np.array(
        [
            [-k1 / m1, k1 / m1, -c1 / m1, c1 / m1],
            [k1 / m2, -(k1 + k2) / m2, c1 / m2, -(c1 + c2) / m2],
        ]
    )
    A = np.vstack([np.hstack([np.zeros((2, 2)), np.eye(2)]), acc])
    B = np.array([[0.0], [0.0], [0.0], [k2 / m2]])
    C = np.vstack([acc, [1.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    D = np.array([[0.0], [k2 / m2], [0.0], [0.0], [0.0]])
    if road_velocity:
        B = np.hstack([B, [[0.0], [0.0], [0.0], [c2 / m2]]])
        D = np.hstack([D, [[0.0], [c2 / m2], [0.0], [0.0], [0.0]]])
    return A, B, C, D


def frequency_response(car: QuarterCar, f: np.ndarray) -> dict[str, np.ndarray]:
    """Complex transfer functions from road elevation to each sensor at frequency ``f`` (Hz).

    Parameters
    ----------
    car : QuarterCar
        Vehicle; per-sample fields give a leading sample axis. The tyre's impedance is
        ``k2 + c2 s``. A nonlinear car is described by its linearisation about rest
        (:meth:`QuarterCar.linearised`).
    f : ndarray
        Frequencies, Hz.

    Returns
    -------
    dict
        ``"a1"`` and ``"a2"`` in (m/s^2)/m, ``"deflection"``, ``"x1"``, ``"x2"`` in m/m; shape
        ``f.shape`` for a scalar car, ``(samples,) + f.shape`` for a per-sample car.
    """
    s = 2j * np.pi * np.asarray(f, dtype=float)
    m1, m2, k1, k2, c1, c2 = (
        np.asarray(getattr(car, field), dtype=float)[..., None]
        if car.n_samples
        else float(getattr(car, field))
        for field in FIELDS + ("c2",)
    )
    z1 = m1 * s**2 + c1 * s + k1  # body impedance
    zs = c1 * s + k1  # suspension
    zt = k2 + c2 * s  # tyre
    den = z1 * (m2 * s**2 + zs + zt) - zs**2
    x2 = zt * z1 / den
    x1 = zs * x2 / z1
    return {"x1": x1, "x2": x2, "deflection": x1 - x2, "a1": s**2 * x1, "a2": s**2 * x2}


def time_steps(duration: float, dt: float) -> int:
    """Points of the time grid ``t = i dt`` over ``duration`` s (both ends in; a duration
    within rounding of a whole number of steps counts that step)."""
    return int(math.floor(duration / dt * (1 + 1e-12))) + 1


def road_to_time(
    profile: np.ndarray, dx: float, speed: float, dt: float, duration: float | None = None
) -> np.ndarray:
    """Resample a spatial profile to the time grid ``t = i * dt`` seen at constant ``speed``.

    Parameters
    ----------
    profile : ndarray
        Elevation at ``x = j * dx``, m, shape ``(m,)`` or ``(samples, m)``.
    dx : float
        Spatial spacing, m.
    speed : float
        Vehicle speed, m/s.
    dt : float
        Time step, s.
    duration : float, optional
        Length of the time grid, s (default: the whole profile, ``(m - 1) dx / speed``).

    Returns
    -------
    ndarray
        Elevation under the tyre at ``x = speed * i * dt`` (linear interpolation), m.
    """
    profile = _checks.finite_signal("profile", profile)
    dx, speed, dt = (_checks.positive(k, v) for k, v in (("dx", dx), ("speed", speed), ("dt", dt)))
    span = (profile.shape[-1] - 1) * dx
    duration = span / speed if duration is None else _checks.positive("duration", duration)
    if speed * duration > span * (1 + 1e-9):
        raise ValueError(
            f"duration {duration} s at {speed} m/s needs {speed * duration:.2f} m of profile, have {span:.2f} m"
        )
    nt = time_steps(duration, dt)
    pos = np.arange(nt) * (speed * dt / dx)
    j = np.minimum(pos.astype(np.int64), profile.shape[-1] - 2)
    w = pos - j
    return profile[..., j] * (1.0 - w) + profile[..., j + 1] * w
