"""Identification steps of the ``adaptive`` estimator (private, vectorised over samples).

docs/modules.md (roadest.estimators._adaptive_ident) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import numpy as np
import scipy.fft

from . import _adaptive_model as model

TUKEY_ALPHA = 0.1
"""Fraction of the run tapered by the identification window (half at each end)."""
NOISE_BAND_NYQUIST = (0.5, 0.95)
"""Band of the top-band noise estimate, fractions of the Nyquist frequency."""
NOISE_FLOOR_REL = 1e-5
"""Least noise PSD, relative to the channel's peak in-band PSD (regularises clean data)."""
RESPONSE_TOP = 4.0
"""Spatial frequency (cycles/m) up to which a road still excites the vehicle: the first zero
of the tyre's 250 mm contact filter. When the top band starts below ``RESPONSE_TOP * V`` the
vehicle responds there, and the top band is not noise only."""
NULL_BAND_HZ = (0.3, 25.0)
"""Band of the kinematic-null noise fit, Hz (also at most 0.2 of Nyquist)."""


def spectra(
    obs: dict[str, np.ndarray], dt: float, mask: np.ndarray | None = None
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Tukey-windowed, PSD-normalised FFT ``Z`` of every sensor, and its frequencies (Hz).

    Parameters
    ----------
    obs : dict
        ``{sensor: (samples, n)}``.
    dt : float
        Time step, s.
    mask : ndarray, optional
        ``(samples, n)`` weights in [0, 1] multiplying the window (a stretch left out of the
        identification); the normalisation follows each sample's window.

    Only the first :func:`fast_length` samples are transformed.
    """
    from scipy import signal as sps  # deferred: scipy.signal costs ~1 s of start-up per job

    n = fast_length(next(iter(obs.values())).shape[-1])
    w = sps.windows.tukey(n, TUKEY_ALPHA)
    if mask is not None:
        w = w * mask[:, :n]
    scale = np.sqrt(2.0 * dt / np.sum(w**2, axis=-1, keepdims=True))
    Z = {
        s: model.rfft((x[:, :n] - x[:, :n].mean(axis=-1, keepdims=True)) * w) * scale
        for s, x in obs.items()
    }
    return Z, scipy.fft.rfftfreq(n, dt)


def window_leak(x: np.ndarray, dt: float, mask: np.ndarray | None = None) -> np.ndarray:
    """Spectrum of ``w'(t) x(t)`` on the grid of :func:`spectra` (same window and scale).

    ``FT(w x') = s FT(w x) - FT(w' x)``: the correction that makes a derivative exact on a
    windowed run (the Tukey window's edges, and a mask's, have ``w' != 0``).
    """
    from scipy import signal as sps

    n = fast_length(x.shape[-1])
    w = sps.windows.tukey(n, TUKEY_ALPHA)
    if mask is not None:
        w = w * mask[:, :n]
    scale = np.sqrt(2.0 * dt / np.sum(w**2, axis=-1, keepdims=True))
    wd = np.gradient(w, dt, axis=-1)
    xc = x[:, :n] - x[:, :n].mean(axis=-1, keepdims=True)
    return model.rfft(wd * xc) * scale


def fast_length(n: int) -> int:
    """The identification's run length: the longest fast FFT length <= n (at most a few
    per cent shorter; a run of a prime length would take ten times longer to transform)."""
    return int(scipy.fft.prev_fast_len(n, real=True))


def top_band_noise(Z: np.ndarray, f: np.ndarray, dt: float) -> np.ndarray:
    """Mean ``|Z|^2`` over 50-95 % of Nyquist, per sample: the white-noise PSD if that band
    holds noise only (an upper bound on it otherwise)."""
    nyq = 0.5 / dt
    hi = (f >= NOISE_BAND_NYQUIST[0] * nyq) & (f <= NOISE_BAND_NYQUIST[1] * nyq)
    return np.compress(hi, np.abs(Z) ** 2, axis=-1).mean(axis=-1)


def kinematic_null_noise(
    obs: dict[str, np.ndarray], dt: float, iters: int = 4
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Noise PSDs from the kinematic identity ``a1 - a2 = d''`` (no model, no road).

    The residual ``r = a1 - a2 - D2[d]`` (``D2`` the central second difference) is formed in
    time, so it holds noise only for any car, road or recorder (its signal part is the
    difference error, ``(w dt)^2 / 12`` of ``d''``, negligible in the fit band). Its
    periodogram is fitted by ``alpha + beta |D2(f)|^2`` (weighted least squares with the
    exponential periodogram's variance, iterated) over :data:`NULL_BAND_HZ`:
    ``alpha = N_a1 + N_a2``, ``beta = N_deflection``.

    Returns
    -------
    alpha, beta, se_alpha : ndarray
        ``(samples,)``, the two PSDs and the standard error of ``alpha``.
    """
    d = obs["deflection"]
    dd = np.empty_like(d)
    dd[:, 1:-1] = (d[:, 2:] - 2.0 * d[:, 1:-1] + d[:, :-2]) / dt**2
    dd[:, 0], dd[:, -1] = dd[:, 1], dd[:, -2]
    Zr, f = spectra({"r": obs["a1"] - obs["a2"] - dd}, dt)
    sel = (f >= NULL_BAND_HZ[0]) & (f <= min(NULL_BAND_HZ[1], 0.1 / dt))
    P = np.abs(np.compress(sel, Zr["r"], axis=-1)) ** 2
    x = ((2.0 - 2.0 * np.cos(2.0 * np.pi * f[sel] * dt)) / dt**2) ** 2
    alpha = P.mean(axis=-1)
    beta = np.zeros_like(alpha)
    for _ in range(iters):
        w = 1.0 / (alpha[:, None] + beta[:, None] * x) ** 2
        a00, a01, a11 = np.sum(w, -1), np.sum(w * x, -1), np.sum(w * x * x, -1)
        r0, r1 = np.sum(w * P, -1), np.sum(w * x * P, -1)
        det = a00 * a11 - a01**2
        alpha = np.maximum((a11 * r0 - a01 * r1) / det, 1e-300)
        beta = np.maximum((a00 * r1 - a01 * r0) / det, 1e-300)
    return alpha, beta, np.sqrt(a11 / det)


def noise_psds(
    obs: dict[str, np.ndarray], Z: dict, f: np.ndarray, dt: float, speed: float, band: np.ndarray
) -> dict[str, np.ndarray]:
    """White-noise PSD of every sensor, per sample, floored.

    Each sensor's top band (:func:`top_band_noise`). When that band lies where the vehicle
    still responds to the road (it starts below ``RESPONSE_TOP * speed``, e.g. a 100 Hz
    logger) and a2 and the deflection are both recorded, a2's noise -- the channel with most
    signal there -- is read instead from the kinematic null (:func:`kinematic_null_noise`,
    ``N_a2 = alpha - N_a1``) where that is significant (above three standard errors) and below
    70 % of the top band's value. Every PSD is floored at :data:`NOISE_FLOOR_REL` of the
    channel's peak 9-bin mean in ``band`` (a boolean mask of the fit bins); a constant channel
    gets 1 (no weight).
    """
    N = {s: top_band_noise(z, f, dt) for s, z in Z.items()}
    if NOISE_BAND_NYQUIST[0] * 0.5 / dt < RESPONSE_TOP * speed and "a2" in Z and "deflection" in Z:
        alpha, _, se = kinematic_null_noise(obs, dt)
        rest = alpha - N["a1"]
        N["a2"] = np.where((rest > 3.0 * se) & (rest < 0.7 * N["a2"]), rest, N["a2"])
    out = {}
    for s, z in Z.items():
        P = np.compress(band, np.abs(z) ** 2, axis=-1)
        c = np.cumsum(np.pad(P, ((0, 0), (1, 0))), axis=-1)
        peak = ((c[:, 9:] - c[:, :-9]) / 9.0).max(axis=-1)
        level = np.maximum(N[s], NOISE_FLOOR_REL * peak)
        out[s] = np.where(level > 0, level, 1.0)
    return out


def ratio_fit(
    Z: dict,
    N: dict,
    s: np.ndarray,
    sel: np.ndarray,
    p0: float,
    q0: float,
    iters: int = 3,
    extra: np.ndarray | None = None,
    leak: np.ndarray | None = None,
):
    """``k1/m1``, ``c1/m1`` (and an asymmetry term) by weighted complex least squares.

    With deflection ``D``: the sprung-mass equation ``A1 = -(p + q s) D - delta Phi``, where
    ``Phi`` (``extra``, optional) is the spectrum of ``|d'|`` on the same grid and window:
    for a damper with compression and rebound coefficients ``c_c`` and ``c_r``,
    ``c(d') d' = c1 d' + (c_r - c_c) / 2 |d'|`` with ``c1`` their mean, so
    ``delta = (c_r - c_c) / (2 m1)``. Without the deflection but with ``A2``:
    ``(A2 - A1)(p + q s) = s^2 A1`` (``x1 / x2 = 1 + s^2 / (p + q s)``; no asymmetry term).
    Both are linear in the unknowns; each bin is weighted by the inverse variance of its
    residual under the white noise of both sensors (errors in variables), re-evaluated
    ``iters`` times.

    Parameters
    ----------
    Z, N : dict
        Spectra ``(samples, nf)`` and noise PSDs ``(samples,)`` per sensor.
    s : ndarray
        Laplace variable of the grid, ``(nf,)``.
    sel : ndarray of bool
        Bins used, ``(nf,)``.
    p0, q0 : float
        Nominal ``k1/m1`` (1/s^2) and ``c1/m1`` (1/s): the starting weights, and the value
        where the fit fails.
    extra : ndarray, optional
        ``Phi``, ``(samples, nf)``; only with the deflection.
    leak : ndarray, optional
        Spectrum of ``w' d`` (the window's derivative times the deflection, as
        :func:`window_leak` returns it): the windowed rate is ``FT(w d') = s D - leak``, so
        with it the sprung-mass equation holds exactly on the windowed run.

    Returns
    -------
    p, q, delta, se_delta : ndarray
        ``(samples,)``; ``delta`` and its standard error are 0 and inf without ``extra``.
    """
    s = s[sel]
    if "deflection" in Z:
        y = np.compress(sel, Z["a1"], axis=-1)
        x = -np.compress(sel, Z["deflection"], axis=-1)

        def var(p, q):
            return (
                N["a1"][:, None]
                + np.abs(p[:, None] + q[:, None] * s) ** 2 * N["deflection"][:, None]
            )
    else:
        if extra is not None:
            raise ValueError("the asymmetry term needs the deflection")
        y = s**2 * np.compress(sel, Z["a1"], axis=-1)
        x = np.compress(sel, Z["a2"], axis=-1) - np.compress(sel, Z["a1"], axis=-1)

        def var(p, q):
            z = p[:, None] + q[:, None] * s
            return np.abs(z) ** 2 * N["a2"][:, None] + np.abs(z + s**2) ** 2 * N["a1"][:, None]

    rate = (
        s * x if leak is None or "deflection" not in Z else s * x + np.compress(sel, leak, axis=-1)
    )
    regs = [x, rate] + ([-np.compress(sel, extra, axis=-1)] if extra is not None else [])
    k = len(regs)
    b = y.shape[0]
    p, q = np.full(b, p0), np.full(b, q0)
    coef = np.zeros((b, k))
    G = np.empty((b, k, k))
    for _ in range(iters):
        w = 1.0 / var(p, q)
        rhs = np.empty((b, k))
        for i in range(k):
            rhs[:, i] = np.sum(w * np.real(np.conj(regs[i]) * y), -1)
            for j in range(i, k):
                G[:, i, j] = G[:, j, i] = np.sum(w * np.real(np.conj(regs[i]) * regs[j]), -1)
        coef = _solve(G, rhs)
        p = np.where(np.isfinite(coef[:, 0]) & (coef[:, 0] > 0), coef[:, 0], p0)
        q = np.where(np.isfinite(coef[:, 1]) & (coef[:, 1] > 0), coef[:, 1], q0)
    if extra is None:
        return p, q, np.zeros(b), np.full(b, np.inf)
    # Covariance of a weighted LS on complex bins: each bin gives two real equations of
    # variance var / 2, so cov = (2 G)^-1 with G built from real parts as above.
    with np.errstate(invalid="ignore", divide="ignore"):
        cov = np.linalg.pinv(2.0 * G)
    delta = np.where(np.isfinite(coef[:, 2]), coef[:, 2], 0.0)
    return p, q, delta, np.sqrt(np.maximum(cov[:, 2, 2], 0.0))


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-sample ``A x = b`` (NaN where singular, so one sample never affects another)."""
    out = np.full(b.shape, np.nan)
    ok = np.all(np.isfinite(A), axis=(1, 2)) & np.all(np.isfinite(b), axis=1)
    if ok.any():
        det_ok = np.abs(np.linalg.det(A[ok])) > 0
        idx = np.flatnonzero(ok)[det_ok]
        if idx.size:
            out[idx] = np.linalg.solve(A[idx], b[idx][..., None])[..., 0]
    return out


THETA_FROM_U = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.5, 1.0]])
"""``theta = u @ THETA_FROM_U.T``: the physical coordinates ``u = (log m1, log p,
log(q / sqrt(p)))`` (``p = k1/m1 = (2 pi f_body)^2``, ``q / sqrt(p) = 2 zeta``) in which the
physical ranges are a box."""


def to_physical(theta: np.ndarray) -> np.ndarray:
    """``(log m1, log p, log q)`` -> ``(log m1, log p, log(q / sqrt(p)))``, ``(samples, 3)``."""
    u = np.array(theta, dtype=float, copy=True)
    u[..., 2] = theta[..., 2] - 0.5 * theta[..., 1]
    return u


def from_physical(u: np.ndarray) -> np.ndarray:
    """Inverse of :func:`to_physical` (elementwise, so a sample's result never depends on the
    batch it is in, as a matrix product's kernel may)."""
    theta = np.array(u, dtype=float, copy=True)
    theta[..., 2] = u[..., 2] + 0.5 * u[..., 1]
    return theta


def _log_mkc(theta: np.ndarray) -> np.ndarray:
    """``log(m1, k1, c1)`` of ``theta = log(m1, p, q)`` (elementwise)."""
    return np.stack([theta[:, 0], theta[:, 0] + theta[:, 1], theta[:, 0] + theta[:, 2]], -1)


class CarPrior:
    """Gaussian prior on ``log(m1, k1, c1)``: what the user knows of the car.

    Parameters
    ----------
    centre : ndarray
        ``log`` of the prior's m1 (kg), k1 (N/m) and c1 (N s/m), ``(3,)``.
    sigma : ndarray
        Standard deviations of the three logs, ``(3,)``; ``inf`` for no prior on one.

    The negative log-density (constants dropped) of ``theta = (log m1, log p, log q)`` is
    ``0.5 sum(((A theta - centre) / sigma)^2)`` with ``A theta = log(m1, k1, c1)``.
    """

    A = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 0.0, 1.0]])

    def __init__(self, centre, sigma):
        self.centre = np.asarray(centre, dtype=float)
        sigma = np.asarray(sigma, dtype=float)
        self.precision = np.where(np.isfinite(sigma), 1.0 / sigma**2, 0.0)

    def value(self, theta: np.ndarray) -> np.ndarray:
        r = _log_mkc(theta) - self.centre
        return 0.5 * np.sum(self.precision * r * r, axis=-1)

    def gradient(self, theta: np.ndarray) -> np.ndarray:
        w = self.precision * (_log_mkc(theta) - self.centre)  # A^T w, elementwise
        return np.stack([w[:, 0] + w[:, 1] + w[:, 2], w[:, 1], w[:, 2]], -1)

    def hessian(self) -> np.ndarray:
        """``(3, 3)``, or ``(samples, 3, 3)`` for a per-sample prior (:meth:`tightened`)."""
        p = self.precision
        return np.einsum("ji,...j,jk->...ik", self.A, p, self.A)

    def tightened(self, m1_factor: np.ndarray) -> CarPrior:
        """The same prior with the precision of ``log m1`` multiplied by ``m1_factor`` per
        sample, ``(samples,)``: a likelihood tempered by ``1 / m1_factor`` in m1 only."""
        out = object.__new__(CarPrior)
        out.centre = self.centre
        prec = np.tile(np.atleast_2d(self.precision)[:1], (np.size(m1_factor), 1))
        prec[:, 0] = prec[:, 0] * np.asarray(m1_factor, dtype=float)
        out.precision = prec
        return out

    def take(self, rows) -> CarPrior:
        """The prior of the samples ``rows`` (itself when it is not per sample)."""
        if self.precision.ndim == 1:
            return self
        out = object.__new__(CarPrior)
        out.centre, out.precision = self.centre, self.precision[rows]
        return out


BLOCK_REL = 0.04
"""Relative width of the likelihood's frequency blocks: neighbouring bins are pooled into
blocks at most this fraction of their frequency wide (single bins below about 5 Hz for a 9 s
run); the model is smooth on that scale (the wheel hop, damping ratio about 0.4, is about
8 Hz wide)."""


def block_ids(f: np.ndarray, rel: float | None = None) -> np.ndarray:
    """Block index of every fit bin: ``K(f) = max(1, rel f / df)`` bins per block
    (``rel`` default :data:`BLOCK_REL`)."""
    rel = BLOCK_REL if rel is None else rel
    if f.size < 2:
        return np.zeros(f.size, dtype=int)
    df = f[1] - f[0]
    per = np.maximum(1.0, np.floor(rel * f / df))
    return np.floor(np.cumsum(1.0 / per) - 1.0 / per[0] + 1e-9).astype(int)


class Whittle:
    """Negative Whittle log-likelihood of the rank-one-plus-noise model, per sample.

    Bins are pooled in blocks (:func:`block_ids`) on which the model is taken constant:
    with the noise-whitened spectra ``z_k = N^-1/2 Z_k`` and ``M = sum_k z_k z_k^H`` over the
    ``K`` bins of a block, its term is ``K log(1 + t g) - t h^H M h / (1 + t g)`` (the
    per-bin likelihood summed, ``|u_k|^2 = h^H z_k z_k^H h``), ``h`` noise-whitened.

    Parameters
    ----------
    Z : dict
        Spectra of the sensors on the fit bins, each ``(samples, nf)``.
    N : dict
        Noise PSDs, each ``(samples,)``.
    s : ndarray
        Laplace variable of the fit bins (``_adaptive_model.s_grid``).
    L : ndarray
        ``ln(n / n0)`` of the fit bins.
    speed : float
        m/s.
    m2, k2, c2 : float
        Unsprung mass (kg), tyre stiffness (N/m) and damping (N s/m).
    blocks : ndarray of int, optional
        Block index of every bin (non-decreasing); default: every bin its own block.
    car_prior : CarPrior, optional
        Added to the value (``__call__``) and to :func:`polish`'s score and information.
    """

    def __init__(self, Z, N, s, L, speed, m2, k2, c2, blocks=None, car_prior=None):
        self.sensors = list(Z)
        self.car_prior = car_prior
        self.Z, self.N = Z, N
        self.speed, self.m2, self.k2, self.c2 = speed, m2, k2, c2
        self.blocks = np.arange(len(s)) if blocks is None else np.asarray(blocks)
        starts = np.flatnonzero(np.r_[True, np.diff(self.blocks) != 0])
        self.K = np.diff(np.r_[starts, len(s)]).astype(float)
        self.s = np.add.reduceat(s, starts) / self.K if len(s) else s
        self.L = np.add.reduceat(L, starts) / self.K if len(L) else L
        self.sq = {k: 1.0 / np.sqrt(N[k])[:, None] for k in self.sensors}
        z = {k: Z[k] * self.sq[k] for k in self.sensors}
        self.M = {}
        for i, a in enumerate(self.sensors):
            for b in self.sensors[i:]:
                prod = z[a] * np.conj(z[b])
                self.M[a, b] = np.add.reduceat(prod, starts, axis=-1) if len(s) else prod
        for a in self.sensors:
            self.M[a, a] = self.M[a, a].real

    def take(self, rows) -> Whittle:
        """The same likelihood for the samples ``rows`` only."""
        sub = object.__new__(Whittle)
        sub.__dict__.update(self.__dict__)
        sub.Z = {k: v[rows] for k, v in self.Z.items()}
        sub.N = {k: v[rows] for k, v in self.N.items()}
        sub.sq = {k: v[rows] for k, v in self.sq.items()}
        sub.M = {k: v[rows] for k, v in self.M.items()}
        if self.car_prior is not None:
            sub.car_prior = self.car_prior.take(rows)
        return sub

    def with_prior(self, car_prior: CarPrior | None) -> Whittle:
        """The same likelihood with another car prior."""
        out = object.__new__(Whittle)
        out.__dict__.update(self.__dict__)
        out.car_prior = car_prior
        return out

    def responses(self, theta: np.ndarray) -> dict:
        """Road-to-sensor responses of the cars ``theta`` (log m1, p, q) at the block centres."""
        e = np.exp(theta[:, :3])
        return model.transfer(
            e[:, 0], e[:, 1], e[:, 2], self.m2, self.k2, self.c2, self.s, self.sensors
        )[0]

    def quad(self, x: dict, y: dict) -> np.ndarray:
        """``x^H M y`` per block for noise-whitened vectors ``x``, ``y`` (complex)."""
        out = 0.0
        for (a, b), m in self.M.items():
            out = out + np.conj(x[a]) * m * y[b]
            if a != b:
                out = out + np.conj(x[b]) * np.conj(m) * y[a]
        return out

    def stats(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``g = h^H N^-1 h`` and ``h^H N^-1/2 M N^-1/2 h`` per block, ``(samples, nb)``."""
        H = self.responses(theta)
        hh = {k: H[k] * self.sq[k] for k in self.sensors}
        g = sum(h.real**2 + h.imag**2 for h in hh.values())
        return g, self.quad(hh, hh).real

    def value(self, g, u2, beta, kind):
        """Negative log-likelihood from the statistics and prior parameters."""
        return np.sum(self.block_values(g, u2, beta, kind), axis=-1)

    def block_values(self, g, u2, beta, kind):
        """The negative log-likelihood's term of every block, ``(samples, nb)``."""
        X, off = model.design(self.L, kind, self.speed)
        t = np.exp(np.clip(beta @ X.T + off, -700.0, 300.0))
        a = 1.0 + t * g
        return self.K * np.log(a) - t * u2 / a

    def penalty(self, theta: np.ndarray) -> np.ndarray:
        """The car prior's negative log-density at ``theta``, per sample (0 without one)."""
        if self.car_prior is None:
            return np.zeros(theta.shape[0])
        return self.car_prior.value(theta)

    def __call__(self, theta, beta, kind):
        return self.value(*self.stats(theta), beta, kind) + self.penalty(theta)

    def profile_prior(self, g, u2, beta, kind, steps=8):
        """Minimise over the prior parameters for fixed vehicle statistics (Fisher scoring).

        The score and Fisher information of ``log S_r`` per block are
        ``K t g / a - t u2 / a^2`` and ``K (t g / a)^2`` (``t = S_r``, ``a = 1 + t g``).

        Returns
        -------
        beta, value : ndarray
            ``(samples, k)`` and ``(samples,)``.
        """
        X, off = model.design(self.L, kind, self.speed)
        k = X.shape[1]
        XX = (X[:, :, None] * X[:, None, :]).reshape(X.shape[0], k * k)
        for _ in range(steps):
            t = np.exp(np.clip(beta @ X.T + off, -700.0, 300.0))
            a = 1.0 + t * g
            tg = t * g / a
            score = self.K * tg - t * u2 / a**2
            info = ((self.K * tg * tg) @ XX).reshape(-1, k, k) + 1e-12 * np.eye(k)
            step = -np.linalg.solve(info, (score @ X)[..., None])[..., 0]
            beta = model.clip_prior(beta + np.clip(step, -2.0, 2.0))
        return beta, self.value(g, u2, beta, kind)


def search_m1(
    like: Whittle,
    p: np.ndarray,
    q: np.ndarray,
    beta: np.ndarray,
    kind: str,
    lo,
    hi,
    n_grid: int,
    refine: int = 3,
):
    """1-D search of ``log m1`` (``p``, ``q`` fixed; prior parameters profiled out; the car
    prior added).

    A grid of ``n_grid`` points over ``[lo, hi]`` (log m1; scalars or per sample), then
    ``refine`` steps of safeguarded parabolic interpolation inside the bracket around the best
    grid point. Each grid point's prior fit starts from its neighbour's.

    Returns
    -------
    lm1, beta, value : ndarray
        The best ``log m1`` ``(samples,)``, its prior parameters and likelihood.
    """
    b = p.size
    lp, lq = np.log(p), np.log(q)

    def evaluate(lm1, beta0, steps=5):
        theta = np.column_stack([lm1, lp, lq])
        be, val = like.profile_prior(*like.stats(theta), beta0.copy(), kind, steps)
        return be, val + like.penalty(theta)

    lo, hi = np.broadcast_to(lo, (b,)), np.broadcast_to(hi, (b,))
    grid = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, n_grid)
    vals = np.empty((b, n_grid))
    betas = []
    for j in range(n_grid):
        bj, vals[:, j] = evaluate(grid[:, j], betas[-1] if betas else beta, 8 if j == 0 else 5)
        betas.append(bj)
    rows = np.arange(b)
    jbest = np.argmin(vals, axis=1)
    best_x, best_f = grid[rows, jbest], vals[rows, jbest]
    best_beta = np.stack(betas, 1)[rows, jbest]
    i = np.clip(jbest, 1, n_grid - 2)
    x0, x1, x2 = grid[rows, i - 1], grid[rows, i], grid[rows, i + 1]
    f0, f1, f2 = vals[rows, i - 1], vals[rows, i], vals[rows, i + 1]
    for _ in range(refine):
        num = (x1 - x0) ** 2 * (f1 - f2) - (x1 - x2) ** 2 * (f1 - f0)
        den = (x1 - x0) * (f1 - f2) - (x1 - x2) * (f1 - f0)
        with np.errstate(divide="ignore", invalid="ignore"):
            xv = x1 - 0.5 * num / den
        ok = np.isfinite(xv) & (den < 0)  # den < 0: the parabola through the bracket is convex
        xv = np.where(ok, np.clip(xv, x0, x2), x1)
        bv, fv = evaluate(xv, best_beta)
        better = fv < best_f
        best_x = np.where(better, xv, best_x)
        best_f = np.where(better, fv, best_f)
        best_beta = np.where(better[:, None], bv, best_beta)
        left, win = xv < x1, fv < f1  # shrink the bracket around the better of x1 and xv
        nx0 = np.where(win, np.where(left, x0, x1), np.where(left, xv, x0))
        nx2 = np.where(win, np.where(left, x1, x2), np.where(left, x2, xv))
        nf0 = np.where(win, np.where(left, f0, f1), np.where(left, fv, f0))
        nf2 = np.where(win, np.where(left, f1, f2), np.where(left, f2, fv))
        x1, f1 = np.where(win, xv, x1), np.minimum(fv, f1)
        x0, x2, f0, f2 = nx0, nx2, nf0, nf2
    return best_x, best_beta, best_f


def _score_and_information(like, theta, beta, X, off):
    """Gradient and Fisher information of the likelihood in ``(theta, beta)`` (see
    :func:`polish`), ``(samples, k)`` and ``(samples, k, k)``."""
    b, kv = theta.shape
    k = kv + X.shape[1]
    K = like.K
    H, dH = model.transfer_and_derivatives(theta, like.m2, like.k2, like.c2, like.s, like.sensors)
    hh = {s: H[s] * like.sq[s] for s in like.sensors}
    V = [{s: dH[i][s] * like.sq[s] for s in like.sensors} for i in range(kv)]
    g = sum(h.real**2 + h.imag**2 for h in hh.values())
    Mh = {  # (M h)_a = sum_b M_ab h_b, M Hermitian
        a: sum(
            (like.M[a, c] if (a, c) in like.M else np.conj(like.M[c, a])) * hh[c]
            for c in like.sensors
        )
        for a in like.sensors
    }
    u2 = sum(np.conj(hh[a]) * Mh[a] for a in like.sensors).real
    t = np.exp(np.clip(beta @ X.T + off, -700.0, 300.0))
    a = 1.0 + t * g
    kap = t / a
    dl_dg = K * t / a + t * t * u2 / a**2
    dl_dlt = K * t * g / a - t * u2 / a**2
    alpha = [sum(np.conj(hh[s]) * V[i][s] for s in like.sensors) for i in range(kv)]
    grad = np.empty((b, k))
    F = np.empty((b, k, k))
    t2 = K * t * t
    for i in range(kv):
        vMh = sum(np.conj(V[i][s]) * Mh[s] for s in like.sensors)
        grad[:, i] = np.sum(2.0 * dl_dg * alpha[i].real - 2.0 * (t / a) * vMh.real, -1)
        for j in range(i, kv):
            vij = sum(np.conj(V[i][s]) * V[j][s] for s in like.sensors)
            val = t2 * (
                2.0 * np.real(alpha[i] * alpha[j]) / a**2
                + (2.0 * g / a) * np.real(vij - kap * np.conj(alpha[i]) * alpha[j])
            )
            F[:, i, j] = F[:, j, i] = np.sum(val, -1)
        cross = (2.0 * t2 * g * alpha[i].real / a**2) @ X
        F[:, i, kv:] = cross
        F[:, kv:, i] = cross
    grad[:, kv:] = dl_dlt @ X
    tg = t * g / a
    kp = X.shape[1]
    F[:, kv:, kv:] = ((K * tg * tg) @ (X[:, :, None] * X[:, None, :]).reshape(-1, kp * kp)).reshape(
        -1, kp, kp
    )
    return grad, F


def car_sd(like: Whittle, theta, beta, codes, held) -> np.ndarray:
    """Standard deviations of the identified car's ``log m1``, ``log f_body`` and ``log
    zeta`` (their relative uncertainties), from the inverse of the Fisher information of the
    likelihood with its car prior at the fit (the Cramer-Rao bound; the road prior's
    parameters included), ``(samples, 3)``.

    ``codes`` are the prior kinds fitted (:data:`_adaptive_model.PRIOR_KINDS` indices),
    ``held`` (``(samples, 3)`` bool) the physical coordinates held at the nominal car's
    value: their standard deviation is NaN, and the others are those with them held.
    Measured on simulated quarter-cars +-60 % off at 9.5 dB (12 runs of 300 m): with three
    sensors a median 6 % against an m1 error of 4 % rms, with a1 alone 9 % against 2 to 4 %
    (tests/test_adaptive.py): conservative.
    """
    b = theta.shape[0]
    out = np.full((b, 3), np.nan)
    to_u = np.array([[1.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 1.0]])  # u -> log f, log 2z
    for code in np.unique(codes):
        rows = np.flatnonzero(codes == code)
        k = int(code) + 1
        X, off = model.design(like.L, model.PRIOR_KINDS[code], like.speed)
        sub = like.take(rows)
        _, F = _score_and_information(sub, theta[rows], beta[rows, :k], X, off)
        if sub.car_prior is not None:
            F[:, :3, :3] += sub.car_prior.hessian()
        B = np.eye(F.shape[1])
        B[:3, :3] = THETA_FROM_U
        F = B.T @ F @ B  # in the physical coordinates u
        h = held[rows]
        for i in range(3):
            F[h[:, i], i, :] = 0.0
            F[h[:, i], :, i] = 0.0
            F[h[:, i], i, i] = 1.0
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            ok = np.all(np.isfinite(F), axis=(1, 2)) & (np.linalg.cond(F) < 1e14)
            cu = np.full((rows.size, 3, 3), np.nan)
            if ok.any():
                cu[ok] = np.linalg.inv(F[ok])[:, :3, :3]
            sd = np.sqrt(np.einsum("ij,bjk,ik->bi", to_u, cu, to_u))
        out[rows] = np.where(h | ~np.isfinite(sd), np.nan, sd)
    return out


def polish(
    like: Whittle,
    theta: np.ndarray,
    beta: np.ndarray,
    kind: str,
    lower: np.ndarray,
    upper: np.ndarray,
    iters: int = 6,
    tol: float = 1e-3,
    fixed: tuple[int, ...] = (),
    physical: bool = False,
):
    """Joint Fisher scoring (Levenberg-damped) of ``theta = log(m1, p, q)`` and ``beta``.

    For ``Sigma = N + t h h^H`` the score is ``tr(Sigma^-1 dSigma) - Z^H Sigma^-1 dSigma
    Sigma^-1 Z`` and the Fisher information ``tr(Sigma^-1 dSigma_i Sigma^-1 dSigma_j)``; in
    the noise-whitened variables (``h``, ``v_i = dh/dtheta_i``, ``a = 1 + t g``,
    ``kappa = t / a``, ``alpha_i = h^H v_i``) the vehicle block is
    ``t^2 [2 Re(alpha_i alpha_j) / a^2 + (2 g / a) Re(v_i^H v_j - kappa conj(alpha_i) alpha_j)]``,
    the vehicle-prior block ``2 t^2 g Re(alpha_i) / a^2 X_j`` and the prior block
    ``(t g / a)^2 X_i X_j``; ``dh`` exact (``_adaptive_model.transfer_and_derivatives``). A step is
    kept where it lowers the likelihood (else the damping grows), per sample; ``theta`` stays
    in ``[lower, upper]``; the columns ``fixed`` of ``theta`` are held. With ``physical``,
    the steps, the bounds and ``fixed`` are in the coordinates of :func:`to_physical`
    (``log m1``, ``log p``, ``log(2 zeta)``), where the physical ranges are a box. The car
    prior of ``like`` (if any) adds its gradient and Hessian.

    Returns
    -------
    theta, beta, value, converged : ndarray
        ``converged``: the last accepted step moved every parameter by less than ``tol``.
    """
    X, off = model.design(like.L, kind, like.speed)
    b, kv = theta.shape
    theta, beta = theta.copy(), beta.copy()
    lam = np.full(b, 1e-3)
    f0 = like(theta, beta, kind)
    done = np.zeros(b, bool)
    for _ in range(iters):
        act = np.flatnonzero(~done)  # converged samples are frozen (and cost nothing)
        if not act.size:
            break
        sub = like if act.size == b else like.take(act)
        grad, F = _score_and_information(sub, theta[act], beta[act], X, off)
        if sub.car_prior is not None:
            grad[:, :kv] += sub.car_prior.gradient(theta[act])
            F[:, :kv, :kv] += sub.car_prior.hessian()
        if physical:  # theta = M u (THETA_FROM_U): grad_u = M^T grad, F_u = M^T F M
            grad[:, 1] += 0.5 * grad[:, 2]
            F[:, :, 1] += 0.5 * F[:, :, 2]
            F[:, 1, :] += 0.5 * F[:, 2, :]
        for i in fixed:
            F[:, i, :], F[:, :, i], grad[:, i] = 0.0, 0.0, 0.0
            F[:, i, i] = 1.0
        k = F.shape[1]
        diag = np.maximum(np.diagonal(F, 0, 1, 2), 1e-12)
        th, be, fa, la = theta[act], beta[act], f0[act], lam[act]
        x0 = to_physical(th) if physical else th
        accepted = np.zeros(act.size, bool)
        size = np.zeros(act.size)
        for _ in range(4):
            todo = ~accepted
            A = F + (la[:, None] * diag)[:, :, None] * np.eye(k)
            step = np.clip(np.nan_to_num(_solve(A, -grad)), -0.3, 0.3)
            x_t = np.clip(x0 + step[:, :kv], lower, upper)
            th_t = from_physical(x_t) if physical else x_t
            be_t = model.clip_prior(be + step[:, kv:])
            ft = sub(th_t, be_t, kind)
            ok = todo & (ft <= fa)
            size = np.where(ok, np.max(np.abs(step), axis=1), size)
            th = np.where(ok[:, None], th_t, th)
            x0 = np.where(ok[:, None], x_t, x0)
            be = np.where(ok[:, None], be_t, be)
            fa = np.where(ok, ft, fa)
            la = np.where(ok, la * 0.3, np.where(todo, la * 10.0, la))
            accepted |= ok
            if accepted.all():
                break
        theta[act], beta[act], f0[act], lam[act] = th, be, fa, la
        done[act] = accepted & (size < tol)
    return theta, beta, f0, done


MISFIT_BAND_OCTAVES = 1.0
"""Width of the bands whose m1 scores :func:`m1_misfit` compares, octaves of frequency."""
MISFIT_STEP = 0.05
"""Step in ``log m1`` of :func:`m1_misfit`'s central differences."""
MISFIT_LEVEL = 0.95
"""A dispersion below the chi-square quantile of this level is taken for the road prior's
own scatter (the likelihood keeps its full weight)."""


def m1_misfit(like: Whittle, theta: np.ndarray, beta: np.ndarray, codes: np.ndarray):
    """How far the bands of the recording agree about m1: the likelihood's weight for it.

    At the fit (``theta``; ``beta`` and the prior families ``codes`` per sample), each
    block's profile score for ``log m1`` (the road prior's parameters re-fitted at
    ``log m1 +- MISFIT_STEP``, central differences) is summed over bands of
    :data:`MISFIT_BAND_OCTAVES`; with the profile curvature ``H`` (its second difference)
    and each band's share ``H_j``, the scores' dispersion is
    ``phi = J / (J - 1) sum_j (S_j - H_j / H S)^2 / H`` over the ``J`` bands. If the
    model holds, the band scores are independent with variance ``H_j`` and ``phi`` is about
    1 (a chi-square with ``J - 1`` degrees of freedom over ``J - 1``); where the road's
    spectrum does not follow the prior family, the bands read different m1 and ``phi``
    grows. The weight is 1 below the chi-square's :data:`MISFIT_LEVEL` quantile, else
    ``1 / phi`` (the sandwich, or Godambe, information ``H / phi`` of a misspecified
    likelihood, with the bands' scatter as the score's variance).

    Returns
    -------
    weight, information : ndarray
        ``(samples,)`` each: the weight in (0, 1] and the untempered curvature ``H`` of the
        profile likelihood in ``log m1`` (its car prior not included).
    """
    from scipy import stats

    b = theta.shape[0]
    weight, info = np.ones(b), np.full(b, np.nan)
    band = np.floor((like.L - like.L.min()) / (MISFIT_BAND_OCTAVES * np.log(2.0))).astype(int)
    onehot = (band[:, None] == np.unique(band)[None, :]).astype(float)  # (nb, J)
    n_bands = onehot.shape[1]
    if n_bands < 3:
        return weight, info
    cut = stats.chi2.ppf(MISFIT_LEVEL, n_bands - 1) / (n_bands - 1)
    for code in np.unique(codes):
        rows = np.flatnonzero(codes == code)
        sub, kind, k = like.take(rows), model.PRIOR_KINDS[code], int(code) + 1
        vals = []
        for d in (-MISFIT_STEP, 0.0, MISFIT_STEP):
            th = theta[rows].copy()
            th[:, 0] += d
            g, u2 = sub.stats(th)
            be, _ = sub.profile_prior(g, u2, beta[rows, :k].copy(), kind)
            vals.append(sub.block_values(g, u2, be, kind) @ onehot)  # (rows, J)
        score = (vals[2] - vals[0]) / (2.0 * MISFIT_STEP)
        curv = (vals[2] - 2.0 * vals[1] + vals[0]) / MISFIT_STEP**2
        H = curv.sum(-1)
        ok = H > 0
        with np.errstate(invalid="ignore", divide="ignore"):
            share = curv / H[:, None]
            resid = score - share * score.sum(-1, keepdims=True)
            phi = n_bands / (n_bands - 1) * np.sum(resid**2, -1) / H
        phi = np.where(ok & np.isfinite(phi), phi, 1.0)
        weight[rows] = np.where(phi > cut, 1.0 / phi, 1.0)
        info[rows] = np.where(ok, H, np.nan)
    return np.clip(weight, 1e-6, 1.0), info
