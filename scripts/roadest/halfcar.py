"""Half-car (pitch plane) with a phone on a holder: what a survey phone in a real car records.

docs/modules.md (roadest.halfcar) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _checks

G = 9.81
"""Gravitational acceleration, m/s^2."""

_POSITIVE = (
    "m_body",
    "i_pitch",
    "a",
    "b",
    "k_front",
    "c_front",
    "k_rear",
    "c_rear",
    "k_tyre_front",
    "k_tyre_rear",
    "m_wheel_front",
    "m_wheel_rear",
)
_NONNEGATIVE = ("c_tyre_front", "c_tyre_rear")
UNITS = {
    "m_body": "kg",
    "i_pitch": "kg m^2",
    "a": "m",
    "b": "m",
    "k_front": "N/m",
    "c_front": "N s/m",
    "k_rear": "N/m",
    "c_rear": "N s/m",
    "k_tyre_front": "N/m",
    "k_tyre_rear": "N/m",
    "m_wheel_front": "kg",
    "m_wheel_rear": "kg",
    "c_tyre_front": "N s/m",
    "c_tyre_rear": "N s/m",
    "x_phone": "m",
    "holder_hz": "Hz",
    "holder_zeta": "1",
}
"""Unit of each :class:`HalfCar` field."""
HOLDER_HZ_RANGE = (0.5, 200.0)
"""Accepted holder natural frequencies, Hz (None: a rigid mount)."""
HOLDER_ZETA_RANGE = (0.0, 2.0)
"""Accepted holder damping ratios (exclusive low end)."""
OUTPUTS = (
    "phone",
    "heave",
    "pitch",
    "body_at_phone",
    "wheel_front",
    "wheel_rear",
    "deflection_front",
    "deflection_rear",
    "z",
    "theta",
)
"""Outputs of :func:`state_space` (rows of C) and of :func:`frequency_response`: accelerations
of the phone, the body's heave (m/s^2) and pitch (rad/s^2), the body point under the phone, the
wheels (m/s^2); suspension travel body minus wheel at each axle (m); heave (m) and pitch (rad)."""


@dataclasses.dataclass(frozen=True)
class HalfCar:
    """One side of a two-axle car in the pitch plane, with a phone on a holder; SI units.

    Attributes
    ----------
    m_body : float
        Sprung mass of this side, kg.
    i_pitch : float
        Pitch inertia of this side about the centre of gravity, kg m^2.
    a, b : float
        Distances from the centre of gravity to the front and the rear axle, m.
    k_front, c_front, k_rear, c_rear : float
        Suspension stiffness (N/m) and damping (N s/m) at each axle.
    k_tyre_front, k_tyre_rear : float
        Tyre stiffness, N/m.
    m_wheel_front, m_wheel_rear : float
        Unsprung masses, kg.
    c_tyre_front, c_tyre_rear : float
        Tyre damping, N s/m (>= 0; default 0).
    x_phone : float
        Position of the phone's holder along the body from the centre of gravity, m
        (positive forward; within 1 m beyond either axle).
    holder_hz : float or None
        Natural frequency of the holder, Hz, in :data:`HOLDER_HZ_RANGE`; None: rigid mount.
    holder_zeta : float
        Damping ratio of the holder, in (0, 2] (ignored for a rigid mount).
    """

    m_body: float
    i_pitch: float
    a: float
    b: float
    k_front: float
    c_front: float
    k_rear: float
    c_rear: float
    k_tyre_front: float
    k_tyre_rear: float
    m_wheel_front: float
    m_wheel_rear: float
    c_tyre_front: float = 0.0
    c_tyre_rear: float = 0.0
    x_phone: float = 0.0
    holder_hz: float | None = None
    holder_zeta: float = 0.1

    def __post_init__(self) -> None:
        for name in _POSITIVE:
            object.__setattr__(self, name, _checks.positive(name, getattr(self, name)))
        for name in _NONNEGATIVE:
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float, np.number)) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0 N s/m, got {v!r}")
            if not math.isfinite(v):
                raise ValueError(f"{name} must be a finite number >= 0 N s/m, got {v!r}")
            object.__setattr__(self, name, float(v))
        x = self.x_phone
        lo, hi = -self.b - 1.0, self.a + 1.0
        if isinstance(x, bool) or not isinstance(x, (int, float, np.number)) or not lo <= x <= hi:
            raise ValueError(
                f"x_phone must be a number in [{lo:g}, {hi:g}] m (from 1 m behind the rear axle "
                f"to 1 m ahead of the front axle), got {x!r}"
            )
        object.__setattr__(self, "x_phone", float(x))
        if self.holder_hz is not None:
            f = _checks.positive("holder_hz", self.holder_hz)
            if not HOLDER_HZ_RANGE[0] <= f <= HOLDER_HZ_RANGE[1]:
                raise ValueError(
                    f"holder_hz must be in [{HOLDER_HZ_RANGE[0]}, {HOLDER_HZ_RANGE[1]}] Hz or "
                    f"None (a rigid mount), got {self.holder_hz!r}"
                )
            object.__setattr__(self, "holder_hz", f)
        z = _checks.positive("holder_zeta", self.holder_zeta, upper=HOLDER_ZETA_RANGE[1])
        object.__setattr__(self, "holder_zeta", z)

    @property
    def wheelbase(self) -> float:
        """``a + b``, m."""
        return self.a + self.b

    @property
    def has_tyre_damping(self) -> bool:
        """True when a tyre has damping (the road's velocity is then an input too)."""
        return self.c_tyre_front > 0 or self.c_tyre_rear > 0

    def as_dict(self) -> dict:
        """Every field: ``HalfCar(**car.as_dict())`` rebuilds the car."""
        return dataclasses.asdict(self)

    def replace(self, **changes) -> HalfCar:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)


_FIELDS = tuple(f.name for f in dataclasses.fields(HalfCar))


SEDAN = HalfCar(
    m_body=710.0,
    i_pitch=1215.0,
    a=1.2,
    b=1.5,
    k_front=25200.0,
    c_front=1900.0,
    k_rear=25600.0,
    c_rear=1700.0,
    k_tyre_front=200e3,
    k_tyre_rear=200e3,
    m_wheel_front=40.0,
    m_wheel_rear=35.0,
    x_phone=0.9,
    holder_hz=12.0,
    holder_zeta=0.1,
)
"""One side of a mid-size sedan with a phone on a dashboard holder (module docstring)."""


def _matrices(car: HalfCar) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Mass, damping, stiffness matrices and the road's displacement and velocity loads.

    Degrees of freedom ``q = [z, theta, z_f, z_r(, z_p)]`` (the phone's ``z_p`` with a
    holder); ``M q'' + C q' + K q = Fd [r_f, r_r] + Fv [r_f', r_r']``. The holder's row is
    divided by the phone's mass (unit mass), which leaves the body's rows unloaded.
    """
    a, b, xp = car.a, car.b, car.x_phone
    holder = car.holder_hz is not None
    n = 5 if holder else 4

    def corner(k: float, lever: float, j: int, mat: np.ndarray) -> None:
        # spring/damper between the body point at ``lever`` and the wheel dof ``j``
        g = np.zeros(n)
        g[[0, 1, j]] = [-1.0, -lever, 1.0]  # wheel minus body point: the spring's stretch
        mat += k * np.outer(g, g)

    Mm = np.diag([car.m_body, car.i_pitch, car.m_wheel_front, car.m_wheel_rear] + [1.0] * holder)
    K, Cm = np.zeros((n, n)), np.zeros((n, n))
    corner(car.k_front, a, 2, K)
    corner(car.k_rear, -b, 3, K)
    corner(car.c_front, a, 2, Cm)
    corner(car.c_rear, -b, 3, Cm)
    K[2, 2] += car.k_tyre_front
    K[3, 3] += car.k_tyre_rear
    Cm[2, 2] += car.c_tyre_front
    Cm[3, 3] += car.c_tyre_rear
    if holder:
        w = 2 * np.pi * car.holder_hz
        K[4, [0, 1, 4]] = [-(w**2), -(w**2) * xp, w**2]
        Cm[4, [0, 1, 4]] = np.array([-1.0, -xp, 1.0]) * 2 * car.holder_zeta * w
    Fd, Fv = np.zeros((n, 2)), np.zeros((n, 2))
    Fd[2, 0], Fd[3, 1] = car.k_tyre_front, car.k_tyre_rear
    Fv[2, 0], Fv[3, 1] = car.c_tyre_front, car.c_tyre_rear
    return Mm, Cm, K, Fd, Fv


def _output_rows(car: HalfCar, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows selecting each output of :data:`OUTPUTS` from ``[q, q, q'']`` (displacements,
    unused velocities, accelerations): ``(displacement weights, acceleration weights)``."""
    xp, a, b = car.x_phone, car.a, car.b
    disp, acc = np.zeros((len(OUTPUTS), n)), np.zeros((len(OUTPUTS), n))
    rows = dict(zip(OUTPUTS, range(len(OUTPUTS))))
    if car.holder_hz is not None:
        acc[rows["phone"], 4] = 1.0
    else:
        acc[rows["phone"], :2] = [1.0, xp]
    acc[rows["heave"], 0] = acc[rows["pitch"], 1] = 1.0
    acc[rows["body_at_phone"], :2] = [1.0, xp]
    acc[rows["wheel_front"], 2] = acc[rows["wheel_rear"], 3] = 1.0
    disp[rows["deflection_front"], [0, 1, 2]] = [1.0, a, -1.0]
    disp[rows["deflection_rear"], [0, 1, 3]] = [1.0, -b, -1.0]
    disp[rows["z"], 0] = disp[rows["theta"], 1] = 1.0
    return disp, acc


def state_space(
    car: HalfCar, *, road_velocity: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Continuous state-space model, inputs the front and rear road elevations (m).

    State ``[q, q']`` with ``q = [z, theta, z_f, z_r]`` and, with a holder, the phone's
    ``z_p`` last (m, rad, m/s, rad/s); outputs the rows of :data:`OUTPUTS`.

    Parameters
    ----------
    car : HalfCar
        Vehicle.
    road_velocity : bool
        If True the inputs are ``[r_f, r_r, r_f', r_r']`` (m, m/s), needed when a tyre has
        damping (its wheel feels the road's velocity).

    Returns
    -------
    A, B, C, D : ndarray
        Matrices for ``scipy.signal.lsim`` / ``StateSpace``; B and D have 2 (or 4) columns.
    """
    if car.has_tyre_damping and not road_velocity:
        raise ValueError(
            "state_space: a car with tyre damping needs the road velocity as inputs too: "
            "pass road_velocity=True (inputs [r_f, r_r, r_f', r_r'])"
        )
    Mm, Cm, K, Fd, Fv = _matrices(car)
    n = Mm.shape[0]
    inv = np.linalg.inv(Mm)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-inv @ K, -inv @ Cm]])
    F = np.hstack([Fd, Fv]) if road_velocity else Fd
    B = np.vstack([np.zeros((n, F.shape[1])), inv @ F])
    disp, acc = _output_rows(car, n)
    C = np.hstack([disp, np.zeros_like(disp)]) + acc @ A[n:]
    D = acc @ B[n:]
    return A, B, C, D


def natural_frequencies(car: HalfCar) -> np.ndarray:
    """Undamped natural frequencies, Hz, ascending (eigenvalues of ``M^-1 K``): body heave
    and pitch (coupled unless ``k_f a = k_r b``), two wheel hops and, with a holder, the
    holder's own ``holder_hz`` (the holder does not load the body)."""
    Mm, _, K, _, _ = _matrices(car)
    lam = np.linalg.eigvals(np.linalg.solve(Mm, K))
    return np.sort(np.sqrt(np.abs(lam.real))) / (2 * np.pi)


def axle_responses(car: HalfCar, f) -> dict[str, np.ndarray]:
    """Complex transfer functions of every output from each axle's road, without delay.

    Parameters
    ----------
    car : HalfCar
        Vehicle (tyre impedance ``k_t + c_t s``).
    f : array_like
        Frequencies, Hz.

    Returns
    -------
    dict
        Output name (:data:`OUTPUTS`) -> array of shape ``(2,) + f.shape``: the response to
        the front road (index 0) and to the rear road (index 1); accelerations in
        (m/s^2)/m (pitch (rad/s^2)/m), travel in m/m.
    """
    f = np.asarray(f, dtype=float)
    s = 2j * np.pi * f.ravel()[:, None, None]
    Mm, Cm, K, Fd, Fv = _matrices(car)
    Z = Mm * s**2 + Cm * s + K
    Q = np.linalg.solve(Z, Fd + s * Fv)  # (nf, n, 2)
    disp, acc = _output_rows(car, Mm.shape[0])
    out = disp @ Q + acc @ (s**2 * Q)  # (nf, outputs, 2)
    return {
        name: np.moveaxis(out[:, i, :], -1, 0).reshape((2,) + f.shape)
        for i, name in enumerate(OUTPUTS)
    }


def phone_axle_responses(car: HalfCar, f) -> np.ndarray:
    """The phone's acceleration response to each axle's road, in closed form.

    ``axle_responses(car, f)["phone"]`` without the batched linear solve
    (:func:`phone_axle_responses_many`).

    Parameters
    ----------
    car : HalfCar
        Vehicle.
    f : array_like
        Frequencies, Hz.

    Returns
    -------
    ndarray
        Complex, shape ``(2,) + f.shape``: the response to the front road (index 0) and to
        the rear road (index 1), (m/s^2)/m.
    """
    f = np.asarray(f, dtype=float)
    fields = {name: getattr(car, name) for name in _FIELDS}
    return phone_axle_responses_many(fields, f.ravel())[0].reshape((2,) + f.shape)


def phone_axle_responses_many(fields, f) -> np.ndarray:
    """:func:`phone_axle_responses` of many cars at once.

    Each wheel's equation gives its corner force on the body as ``E r - G y`` (``y`` the
    body point over the axle, ``r`` the road), which leaves a 2 x 2 system in heave and
    pitch, solved by Cramer's rule; the holder (one-way coupled) multiplies the body point's
    acceleration.

    Parameters
    ----------
    fields : mapping
        Every :class:`HalfCar` field (SI units) -> a number or an array of shape ``(k,)``, one
        value per car; ``holder_hz`` None for rigid mounts (all of them). Not checked.
    f : array_like
        Frequencies, Hz, shape ``(nf,)``.

    Returns
    -------
    ndarray
        Complex, shape ``(k, 2, nf)`` (``k`` 1 when every field is a number).
    """
    p = {
        k: v if v is None else np.asarray(v, dtype=float).reshape(-1, 1) for k, v in fields.items()
    }
    s = 2j * np.pi * np.asarray(f, dtype=float)[None, :]
    s2 = s * s

    def corner(k, c, kt, ct, mw):
        kc, t = k + c * s, kt + ct * s
        dw = mw * s2 + kc + t
        return kc * t / dw, kc * (mw * s2 + t) / dw  # E, G

    ef, gf = corner(p["k_front"], p["c_front"], p["k_tyre_front"], p["c_tyre_front"], p["m_wheel_front"])  # fmt: skip
    er, gr = corner(p["k_rear"], p["c_rear"], p["k_tyre_rear"], p["c_tyre_rear"], p["m_wheel_rear"])  # fmt: skip
    a, b, xp = p["a"], p["b"], p["x_phone"]
    a11 = p["m_body"] * s2 + gf + gr
    a12 = a * gf - b * gr
    a22 = p["i_pitch"] * s2 + a * a * gf + b * b * gr
    det = a11 * a22 - a12 * a12
    # heave and pitch per unit front road (right-hand side E_f [1, a]) and rear road (E_r [1, -b])
    z_f, th_f = ef * (a22 - a * a12) / det, ef * (a * a11 - a12) / det
    z_r, th_r = er * (a22 + b * a12) / det, -er * (b * a11 + a12) / det
    out = np.stack([s2 * (z_f + xp * th_f), s2 * (z_r + xp * th_r)], axis=-2)
    if p["holder_hz"] is not None:
        w = 2 * np.pi * p["holder_hz"]
        cw = 2 * p["holder_zeta"] * w * s
        out = out * ((w * w + cw) / (s2 + cw + w * w))[:, None, :]
    return out


def frequency_response(car: HalfCar, f, speed: float) -> dict[str, np.ndarray]:
    """Transfer functions from the road met by the front wheel, wheelbase delay included.

    ``H(f) = H_front(f) + H_rear(f) exp(-2 pi i f L / v)``: at a constant speed ``v`` the rear
    wheel meets the front wheel's road ``L / v`` later.

    Parameters
    ----------
    car : HalfCar
        Vehicle.
    f : array_like
        Frequencies, Hz.
    speed : float
        Constant speed, m/s (> 0).

    Returns
    -------
    dict
        Output name (:data:`OUTPUTS`) -> complex array of the shape of ``f``.
    """
    speed = _checks.positive("speed", speed)
    f = np.asarray(f, dtype=float)
    delay = np.exp(-2j * np.pi * f * car.wheelbase / speed)
    return {k: h[0] + h[1] * delay for k, h in axle_responses(car, f).items()}


@dataclasses.dataclass(frozen=True)
class HalfResponse:
    """Half-car response on the time grid ``t = i * dt``; arrays of shape ``(n,)``.

    Attributes
    ----------
    phone, heave, body_at_phone, wheel_front, wheel_rear : ndarray
        Vertical accelerations, m/s^2 (the phone's is its dynamic vertical acceleration).
    pitch : ndarray
        Pitch acceleration, rad/s^2.
    deflection_front, deflection_rear : ndarray
        Suspension travel, body minus wheel, m.
    z, theta : ndarray
        Heave (m) and pitch (rad) of the body.
    road_front, road_rear : ndarray
        Road elevation under each wheel, m.
    distance : ndarray
        Front axle's position along the profile, m.
    dt : float
        Time step, s.
    """

    phone: np.ndarray
    heave: np.ndarray
    pitch: np.ndarray
    body_at_phone: np.ndarray
    wheel_front: np.ndarray
    wheel_rear: np.ndarray
    deflection_front: np.ndarray
    deflection_rear: np.ndarray
    z: np.ndarray
    theta: np.ndarray
    road_front: np.ndarray
    road_rear: np.ndarray
    distance: np.ndarray
    dt: float

    def specific_force(self, tilt_rad: float = 0.0, *, gravity: float = G) -> np.ndarray:
        """What the phone's accelerometer reads along its own vertical axis, m/s^2.

        ``(a_p + g) cos(alpha + theta) + a_x sin(alpha + theta)``: the axis tilted by the
        mounting tilt ``alpha`` (rad, positive nose up) and the body's pitch ``theta``;
        ``a_x`` the longitudinal acceleration (second derivative of :attr:`distance`). Its
        mean removed, this is :attr:`phone` to within ``g theta^2 / 2`` for a flat phone at
        constant speed (module docstring).
        """
        ax = np.gradient(np.gradient(self.distance, self.dt), self.dt)
        ang = float(tilt_rad) + self.theta
        return (self.phone + gravity) * np.cos(ang) + ax * np.sin(ang)


def max_stable_dt(car: HalfCar) -> float:
    """Largest time step (s) that resolves the fastest mode: a tenth of its period (the
    bilinear transform's period error is then under 3 %)."""
    return float(0.1 / np.max(natural_frequencies(car)))


def wheel_roads(
    road: np.ndarray, dx: float, distance_at_t: np.ndarray, wheelbase: float
) -> tuple[np.ndarray, np.ndarray]:
    """Road under the front and rear wheels at each time, m (linear interpolation).

    Parameters
    ----------
    road : ndarray
        Elevation at ``x = j * dx``, m, shape ``(m,)``.
    dx : float
        Spacing, m.
    distance_at_t : ndarray
        Front axle's position along the profile at each time, m; within the profile.
    wheelbase : float
        ``a + b``, m. Where the rear axle is still before the profile's start it meets the
        first elevation ``road[0]`` (a road that is flat before it starts).
    """
    road = _checks.finite_signal("road", road, ndim=(1,))
    dx = _checks.positive("dx", dx)
    s = _checks.finite_signal("distance_at_t", distance_at_t, ndim=(1,))
    span = (road.size - 1) * dx
    if s.min() < -1e-9 * span or s.max() > span * (1 + 1e-9):
        raise ValueError(
            f"distance_at_t must lie within the profile, [0, {span:.2f}] m, got "
            f"[{s.min():.2f}, {s.max():.2f}] m"
        )
    x = np.arange(road.size) * dx
    return np.interp(s, x, road), np.interp(s - wheelbase, x, road)


def _bilinear(A, B, C, D, dt: float):
    """``scipy.signal.cont2discrete(..., method="bilinear")``'s formulas, with numpy's solver
    (scipy's spends milliseconds of CPU on threads for these 10 x 10 systems)."""
    ima = np.eye(A.shape[0]) - 0.5 * dt * A
    Ad = np.linalg.solve(ima, np.eye(A.shape[0]) + 0.5 * dt * A)
    Bd = np.linalg.solve(ima, dt * B)
    Cd = np.linalg.solve(ima.T, C.T).T
    return Ad, Bd, Cd, D + 0.5 * (C @ Bd)


MODAL_COND_MAX = 1e6
"""Largest condition number of the discrete system's eigenvectors for which
:func:`_run_discrete` runs it mode by mode (else step by step, ``scipy.signal.dlsim``)."""


def _run_discrete(Ad, Bd, Cd, Dd, u: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Outputs ``y_k = Cd x_k + Dd u_k`` of ``x_{k+1} = Ad x_k + Bd u_k`` from ``x_0 = x0``,
    shape ``(n, outputs)``: what ``scipy.signal.dlsim`` returns, computed in modal
    coordinates (``Ad = V diag(lam) V^-1``, each mode a first-order recursion run by
    ``scipy.signal.lfilter``) when the eigenvectors are well conditioned, else by ``dlsim``."""
    import scipy.signal  # deferred: checking a half-car needs none of it

    lam, V = np.linalg.eig(Ad)
    if np.linalg.cond(V) > MODAL_COND_MAX:
        return scipy.signal.dlsim((Ad, Bd, Cd, Dd, 1.0), u, x0=x0)[1]
    Vinv = np.linalg.inv(V)
    # a real system's complex modes come in conjugate pairs (exact ones from LAPACK): one of
    # each pair is run and counted twice
    keep = lam.imag >= 0
    lam, Vinv, W = lam[keep], Vinv[keep], (Cd @ V)[:, keep] * np.where(lam[keep].imag > 0, 2, 1)
    drive = np.empty((u.shape[0], lam.size), complex)  # z_k = lam z_{k-1} + drive_k
    drive[0] = Vinv @ x0
    # einsum, not matmul: a threaded BLAS spends more CPU than it saves on these thin products
    drive[1:] = np.einsum("ni,ki->nk", u[:-1], Vinv @ Bd)
    z = np.empty_like(drive)
    for j, lj in enumerate(lam):
        z[:, j] = scipy.signal.lfilter([1.0], [1.0, -lj], drive[:, j])
    return np.einsum("nk,ok->no", z, W).real + np.einsum("ni,oi->no", u, Dd)


def simulate(
    car: HalfCar, road: np.ndarray, dx: float, distance_at_t: np.ndarray, dt: float
) -> HalfResponse:
    """Drive the half-car over a road profile with any speed profile.

    The state-space model (:func:`state_space`) is discretised with the bilinear (Tustin)
    transform (``scipy.signal.cont2discrete``; for a linear system this is Newmark's average
    acceleration scheme, as :func:`roadest.vehicle.simulate` uses) and run as
    ``scipy.signal.dlsim`` does (mode by mode, :func:`_run_discrete`), from rest in static
    equilibrium on the first road heights.

    Parameters
    ----------
    car : HalfCar
        Vehicle.
    road : ndarray
        Elevation at ``x = j * dx``, m, shape ``(m,)``.
    dx : float
        Profile spacing, m.
    distance_at_t : ndarray
        Front axle's position along the profile at ``t = i * dt``, m, shape ``(n,)`` (e.g.
        ``x0 + speed * t``); the rear wheel meets ``road`` at ``distance_at_t - a - b``.
    dt : float
        Time step, s (at most :func:`max_stable_dt`).

    Returns
    -------
    HalfResponse
        Accelerations, travels and displacements at the grid times.
    """
    dt = _checks.positive("dt", dt)
    limit = max_stable_dt(car)
    if dt > limit:
        raise ValueError(
            f"dt must be <= {limit:.3g} s (a tenth of the fastest mode's period), got {dt}"
        )
    rf, rr = wheel_roads(road, dx, distance_at_t, car.wheelbase)
    u = np.stack([rf, rr], axis=-1)
    if car.has_tyre_damping:
        u = np.hstack([u, np.gradient(u, dt, axis=0)])
    ss = state_space(car, road_velocity=car.has_tyre_damping)
    Ad, Bd, Cd, Dd = _bilinear(*ss, dt)
    u0 = np.where(np.arange(u.shape[1]) < 2, u[0], 0.0)  # rest: the road's heights only
    x0 = np.linalg.solve(np.eye(Ad.shape[0]) - Ad, Bd @ u0)  # static equilibrium on them
    y = _run_discrete(Ad, Bd, Cd, Dd, u, x0)
    out = {name: np.ascontiguousarray(y[:, i]) for i, name in enumerate(OUTPUTS)}
    return HalfResponse(
        **out, road_front=rf, road_rear=rr, distance=np.asarray(distance_at_t, float), dt=dt
    )
