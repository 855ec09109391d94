"""A reference simulator of a car with a survey phone, written without roadest's vehicle models.

Hand-written equations of motion of a half-car (pitch plane) integrated by
``scipy.integrate.solve_ivp``, with what roadest.halfcar leaves out, each switchable: a phone
holder with two degrees of freedom (bounce and rocking, the phone cantilevered off its clamp),
tyre damping, dampers stiffer in rebound than in compression, a causal anti-alias filter in
the logger, a varying speed, a distance from GPS speed, and a reference profile carrying a
profiler's error. docs/real-car.md ("Judged outside its own model") has what each costs.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.integrate
import scipy.signal


@dataclasses.dataclass(frozen=True)
class Car:
    """One side of a car with a phone on a holder, SI units.

    Body: mass ``m_body`` (kg), pitch inertia ``i_pitch`` (kg m^2), the front axle ``a`` m
    ahead of and the rear axle ``b`` m behind the centre of gravity. Each corner: a spring
    ``k_*`` (N/m) and a damper of mean coefficient ``c_*`` (N s/m) between the body and a wheel
    of mass ``m_wheel_*`` (kg) on a tyre of stiffness ``k_tyre_*`` (N/m) and damping
    ``c_tyre_*`` (N s/m). The damper's rebound (extension) coefficient is ``rebound_ratio``
    times its compression one, their mean ``c_*``.

    Holder: a clamp on the body ``x_clamp`` m ahead of the centre of gravity, holding a phone
    of mass ``phone_mass`` (kg) and inertia ``phone_inertia`` (kg m^2, about its centre of
    mass) whose centre of mass sits ``lever`` m ahead of the clamp; the clamp is a vertical
    spring and damper (``holder_hz``: ``sqrt(k / phone_mass) / 2 pi``, ratio ``holder_zeta``)
    and a rotational one (``rock_hz``: ``sqrt(k_r / J_clamp) / 2 pi`` with ``J_clamp`` the
    phone's inertia about the clamp, ratio ``rock_zeta``). The accelerometer sits
    ``sensor_offset`` m ahead of the phone's centre of mass. With ``lever = sensor_offset = 0``
    the rocking neither moves the sensor nor couples to the bounce: a one-degree-of-freedom
    holder at ``holder_hz``.
    """

    m_body: float = 800.0
    i_pitch: float = 1000.0
    a: float = 1.1
    b: float = 1.6
    k_front: float = 30e3
    c_front: float = 2300.0
    k_rear: float = 22e3
    c_rear: float = 1500.0
    k_tyre_front: float = 230e3
    k_tyre_rear: float = 200e3
    m_wheel_front: float = 45.0
    m_wheel_rear: float = 35.0
    c_tyre_front: float = 0.0
    c_tyre_rear: float = 0.0
    rebound_ratio: float = 1.0
    x_clamp: float = 0.7
    phone_mass: float = 0.25
    phone_inertia: float = 8e-4
    lever: float = 0.0
    sensor_offset: float = 0.0
    holder_hz: float = 15.0
    holder_zeta: float = 0.15
    rock_hz: float = 8.0
    rock_zeta: float = 0.08

    def replace(self, **changes) -> Car:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    @property
    def wheelbase(self) -> float:
        """``a + b``, m."""
        return self.a + self.b


def _damper(c_mean: float, ratio: float) -> tuple[float, float]:
    """(compression, rebound) coefficients of mean ``c_mean`` and ratio rebound/compression."""
    comp = 2.0 * c_mean / (1.0 + ratio)
    return comp, ratio * comp


def _rhs_factory(car: Car, profile: np.ndarray, dx: float, motion):
    """The state derivative ``f(t, y)`` and the phone's acceleration ``phone(t, Y)``.

    State ``y = [z, th, zf, zr, zp, ph, z', th', zf', zr', zp', ph']``: body heave (m, up) and
    pitch (rad, nose up: the body point ``x`` m ahead of the centre of gravity is at
    ``z + x th``), the wheels, the phone's centre of mass and its rotation, and their rates;
    all from static equilibrium. ``motion(t) -> (x, v)``: front axle's position on the profile
    (m) and speed (m/s). ``f`` takes one state (plain floats: it runs in the solver's loop),
    ``phone`` states of shape ``(12, n)`` at times ``(n,)``.
    """
    heights = [float(h) for h in profile]
    slopes = [float(s) for s in np.diff(profile) / dx] + [0.0]
    last = len(heights) - 1
    grid = np.arange(profile.size) * dx
    slope_arr = np.asarray(slopes)
    cf_c, cf_r = _damper(car.c_front, car.rebound_ratio)
    cr_c, cr_r = _damper(car.c_rear, car.rebound_ratio)
    m, lev, xc = car.phone_mass, car.lever, car.x_clamp
    j_clamp = car.phone_inertia + m * lev**2
    wh, wr = 2 * math.pi * car.holder_hz, 2 * math.pi * car.rock_hz
    kh, ch = m * wh**2, 2 * car.holder_zeta * m * wh
    kr, cr = j_clamp * wr**2, 2 * car.rock_zeta * j_clamp * wr
    L, a, b = car.wheelbase, car.a, car.b
    kf, kr_s, ktf, ktr = car.k_front, car.k_rear, car.k_tyre_front, car.k_tyre_rear
    ctf, ctr = car.c_tyre_front, car.c_tyre_rear
    mb, ip, mwf, mwr, jp = (
        car.m_body,
        car.i_pitch,
        car.m_wheel_front,
        car.m_wheel_rear,
        car.phone_inertia,
    )

    def road_one(x):  # height (m) and slope of the piecewise linear profile at x (m)
        if x <= 0.0:
            return heights[0], 0.0
        k = int(x / dx)
        if k >= last:
            return heights[last], 0.0
        return heights[k] + slopes[k] * (x - k * dx), slopes[k]

    def road_many(x):
        k = np.clip((x / dx).astype(int), 0, last)
        inside = (x > 0.0) & (x < last * dx)
        return np.interp(x, grid, profile), np.where(inside, slope_arr[k], 0.0)

    def forces(t, y, road, pos):
        z, th, zf, zr, zp, ph, vz, vth, vf, vr, vp, vph = y
        x, v = motion(t)
        rf, sf = road(x)
        rr, sr = road(x - L)
        # suspension: deflection body minus wheel at each axle (positive: extension, rebound)
        df, dr = z + a * th - zf, z - b * th - zr
        uf, ur = vz + a * vth - vf, vz - b * vth - vr
        ff = kf * df + cf_c * uf + (cf_r - cf_c) * pos(uf)  # pulls the body down
        fr = kr_s * dr + cr_c * ur + (cr_r - cr_c) * pos(ur)
        tf = ktf * (rf - zf) + ctf * (sf * v - vf)
        tr = ktr * (rr - zr) + ctr * (sr * v - vr)
        # holder: the clamp point on the phone (lever m behind its centre of mass) against the
        # body point at x_clamp, and the phone's rotation against the body's
        u = (zp - lev * ph) - (z + xc * th)
        du = (vp - lev * vph) - (vz + xc * vth)
        fh = -kh * u - ch * du  # on the phone, at the clamp
        mh = -kr * (ph - th) - cr * (vph - vth)  # torque on the phone
        return (
            vz, vth, vf, vr, vp, vph,
            (-ff - fr - fh) / mb,
            (-a * ff + b * fr - xc * fh - mh) / ip,
            (ff + tf) / mwf,
            (fr + tr) / mwr,
            fh / m,
            (mh - lev * fh) / jp,
        )  # fmt: skip

    def f(t, y):
        return forces(t, y.tolist(), road_one, lambda u: u if u > 0.0 else 0.0)

    def phone(t, y):
        d = forces(t, y, road_many, lambda u: np.maximum(u, 0.0))
        return d[10] + car.sensor_offset * d[11]

    return f, phone


METHOD, RTOL, ATOL = "RK45", 1e-4, 1e-7
"""solve_ivp's method and tolerances (m, rad and their rates: states are millimetres). Against
rtol 1e-6 the phone's acceleration moves by 0.3 % of its RMS, a quarter of the recording's
0.02 m/s^2 noise (measured on a class C road at 15 m/s, 0.5 CPU s per 25 s driven)."""


def constant_speed(x0: float, v: float):
    """``motion(t)`` of a drive at a constant speed ``v`` (m/s) from ``x0`` (m)."""
    return lambda t: (x0 + v * t, v)


def swinging_speed(x0: float, v: float, swing: float, period_s: float):
    """``motion(t)`` of a drive whose speed swings ``v + swing sin(2 pi t / period_s)``."""
    w = 2 * math.pi / period_s

    def motion(t):
        cos, sin = (math.cos, math.sin) if np.ndim(t) == 0 else (np.cos, np.sin)
        return x0 + v * t + swing / w * (1.0 - cos(w * t)), v + swing * sin(w * t)

    return motion


def simulate(car: Car, profile, dx: float, motion, duration_s: float, rate_hz: float = 1000.0):
    """The phone's vertical acceleration (m/s^2) at ``rate_hz`` over ``duration_s``.

    Integrated by ``solve_ivp`` (:data:`METHOD`, :data:`RTOL`, :data:`ATOL`) from rest in static equilibrium on the first road heights. Returns
    ``(t, accel, x)``: sample times (s), acceleration, front axle's position (m).
    """
    profile = np.asarray(profile, float)
    f, phone = _rhs_factory(car, profile, dx, motion)
    x0, _ = motion(0.0)
    idx = np.arange(profile.size) * dx
    r0f, r0r = np.interp(x0, idx, profile), np.interp(x0 - car.wheelbase, idx, profile)
    y0 = _equilibrium(car, r0f, r0r)
    t = np.arange(int(round(duration_s * rate_hz))) / rate_hz
    sol = scipy.integrate.solve_ivp(
        f, (0.0, t[-1]), y0, method=METHOD, t_eval=t, rtol=RTOL, atol=ATOL
    )
    if not sol.success:
        raise RuntimeError(f"refsim: solve_ivp failed: {sol.message}")
    return t, phone(t, sol.y), np.broadcast_to(motion(t)[0], t.shape)


def _equilibrium(car: Car, rf: float, rr: float) -> np.ndarray:
    """Static state on road heights ``rf``, ``rr`` (gravity is in the equilibrium): the wheels
    on the road, the body and the phone on the line through them."""
    zf, zr = rf, rr
    th = (zf - zr) / car.wheelbase
    z = zr + car.b * th
    zp = z + car.x_clamp * th + car.lever * th
    return np.array([z, th, zf, zr, zp, th] + [0.0] * 6)


def log(accel: np.ndarray, fs: float, rate_hz: float, *, causal: bool, order: int = 4,
        cutoff_hz: float = 40.0) -> np.ndarray:  # fmt: skip
    """A logger at ``rate_hz`` from a signal at ``fs``: a Butterworth low-pass (``order``, at
    ``cutoff_hz``) run causally (``sosfilt``, a real chip's filter) or forwards and backwards
    (``sosfiltfilt``, zero phase), then every ``fs / rate_hz``-th sample."""
    sos = scipy.signal.butter(order, cutoff_hz, fs=fs, output="sos")
    y = scipy.signal.sosfilt(sos, accel) if causal else scipy.signal.sosfiltfilt(sos, accel)
    step = int(round(fs / rate_hz))
    return y[::step]


def gps_distance(t: np.ndarray, x: np.ndarray, rng, *, scale: float = 0.01,
                 speed_noise: float = 0.2, fix_hz: float = 1.0) -> np.ndarray:  # fmt: skip
    """Distance from a phone's GPS: the speed at 1 Hz fixes (Doppler), wrong by a factor
    ``1 + scale`` and white noise of ``speed_noise`` m/s, integrated and interpolated to ``t``
    (m from the first sample; non-decreasing)."""
    tf = np.arange(0.0, t[-1] + 1.0 / fix_hz, 1.0 / fix_hz)
    v_true = np.gradient(np.interp(tf, t, x), tf)
    v = np.maximum(v_true * (1.0 + scale) + speed_noise * rng.standard_normal(tf.size), 0.0)
    d = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(tf))])
    return np.interp(t, tf, d)


def profiler(profile: np.ndarray, dx: float, rng, *, noise_m: float = 0.4e-3,
             scale: float = 0.002) -> np.ndarray:  # fmt: skip
    """A profiler's measurement of ``profile``: its distance meter wrong by ``1 + scale``
    (the reading at ``j dx`` is the road at ``j dx / (1 + scale)``) and white elevation
    noise of ``noise_m`` m per point (ASTM E950's Class 1 asks 0.38 mm of precision)."""
    x = np.arange(profile.size) * dx
    out = np.interp(x / (1.0 + scale), x, profile)
    return out + noise_m * rng.standard_normal(profile.size)
