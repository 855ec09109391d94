"""``ica`` and ``ica_oracle``: the paper's Independent Component Analysis, done as its text allows.

docs/modules.md (roadest.estimators.ica) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
import scipy.fft

from .. import spectral as _spectral
from ..units import BAND as DEFAULT_BAND
from ..vehicle import QuarterCar
from . import register

DOMAINS = ("time", "frequency")
REFERENCES = ("wiener", "kalman")
FUNS = ("logcosh", "exp", "cube")
_IGNORED_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, FutureWarning)
"""Warning categories that say nothing about this fit; any other one flags the sample."""


def embed(x: np.ndarray, channels: int, lag: int) -> np.ndarray:
    """Time-delay embedding with zeros before the start.

    Parameters
    ----------
    x : ndarray
        Signal, ``(n,)``.
    channels : int
        Number of channels (>= 1).
    lag : int
        Delay between channels, samples (>= 1).

    Returns
    -------
    ndarray
        ``(n, channels)``, column ``j`` is ``x`` delayed by ``j * lag`` samples.
    """
    return np.ascontiguousarray(_embed_rows(x, channels, lag).T)


def _embed_rows(
    x: np.ndarray, channels: int, lag: int, out: np.ndarray | None = None
) -> np.ndarray:
    """:func:`embed` as ``(channels, n)``, each channel a contiguous row (into ``out``)."""
    n = x.shape[-1]
    out = np.zeros((channels, n)) if out is None else out
    for j in range(channels):
        d = min(j * lag, n)
        out[j, :d] = 0.0
        out[j, d:] = x[: n - d]
    return out


def band_weight(f: np.ndarray, dt: float, speed: float, band: tuple[float, float]) -> np.ndarray:
    """Squared gain of the metrics' 4th-order Butterworth band-pass at ``f`` Hz (filtfilt gain)."""
    from scipy import (
        signal as sps,  # deferred: scipy.signal costs ~1 s of start-up per workflow job
    )

    sos = sps.butter(
        4, [band[0] * speed, band[1] * speed], btype="bandpass", fs=1.0 / dt, output="sos"
    )
    _, h = sps.sosfreqz(sos, worN=f, fs=1.0 / dt)
    return np.abs(h) ** 2


@functools.lru_cache(maxsize=32)
def _band_weight_cached(
    nfft: int, dt: float, speed: float, band: tuple[float, float]
) -> np.ndarray:
    """:func:`band_weight` on the grid of an FFT of length ``nfft``, once per grid (read-only)."""
    w = band_weight(_spectral.frequencies(nfft, dt), dt, speed, band)
    w.flags.writeable = False
    return w


def select(
    sources_f: np.ndarray, ref_f: np.ndarray, weight: np.ndarray
) -> tuple[int, float, float]:
    """Pick the source whose least-squares multiple best matches the reference.

    Parameters
    ----------
    sources_f : ndarray
        One-sided spectra of the real sources, ``(channels, nf)``.
    ref_f : ndarray
        One-sided spectrum of the reference, ``(nf,)``.
    weight : ndarray
        Non-negative weight per bin, ``(nf,)`` (band-pass gain; Parseval's factor 2 for the
        negative frequencies cancels in the ratios).

    Returns
    -------
    index : int
        Chosen source.
    coef : float
        Its least-squares coefficient (sign and scale).
    residual : float
        Relative weighted residual of the fit, in [0, 1].
    """
    ss = np.sum(weight * np.abs(sources_f) ** 2, axis=-1)
    sr = np.sum(weight * np.real(sources_f * np.conj(ref_f)), axis=-1)
    rr = np.sum(weight * np.abs(ref_f) ** 2)
    return _best_fit(ss, sr, rr)


def select_combination(
    unmix: np.ndarray, spectra: np.ndarray, weight: np.ndarray
) -> tuple[int, float, float]:
    """:func:`select` for sources that are real combinations of channels, without forming them.

    The sources' spectra are ``unmix @ channels_f``; the weighted sums :func:`select` needs
    are quadratic and linear forms of the weighted Gram matrix of the channels and the
    reference, ``g = Re(B^* diag(weight) B^T)``, ``B`` = the channels' spectra and the
    reference's: ``sum(weight |s_k|^2) = u_k^T G u_k`` (``G`` the channels' block),
    ``sum(weight Re(s_k conj(r))) = u_k . q`` (``q`` their products with the reference) and
    ``sum(weight |r|^2)`` its last entry. The same choice and coefficients as :func:`select`
    on the formed sources, up to rounding (about 1e-15 relative), at a fraction of the cost.

    Parameters
    ----------
    unmix : ndarray
        Real unmixing, ``(sources, channels)``: source ``k`` is ``unmix[k] @ channels``.
    spectra : ndarray
        One-sided spectra of the real channels, then of the reference, ``(channels + 1, nf)``.
    weight : ndarray
        As for :func:`select`, ``(nf,)``.

    Returns
    -------
    index, coef, residual
        As for :func:`select`.
    """
    # One real matrix product gives G, q and rr: with the spectra seen as interleaved real
    # and imaginary parts, Re(conj(a) b) = a_re b_re + a_im b_im, so each bin's weight
    # appears twice. (Matrix-vector products of these sizes would be spread over threads by
    # BLAS, which costs more than it saves here.)
    parts = np.ascontiguousarray(spectra).view(np.float64)  # (channels + 1, 2 nf)
    g = (parts * np.repeat(weight, 2)) @ parts.T
    ss = np.einsum("ki,ij,kj->k", unmix, g[:-1, :-1], unmix)
    return _best_fit(ss, unmix @ g[:-1, -1], g[-1, -1])


def _best_fit(ss: np.ndarray, sr: np.ndarray, rr: float) -> tuple[int, float, float]:
    """The least-squares choice from the sums ``ss``, ``sr`` (per source) and ``rr``."""
    ok = ss > 0
    coef = np.where(ok, sr / np.where(ok, ss, 1.0), 0.0)
    resid = rr - coef * sr  # ||r - c s||^2 at the optimum
    j = int(np.argmin(resid))
    return j, float(coef[j]), float(resid[j] / rr) if rr > 0 else 1.0


def complex_fastica(
    Z: np.ndarray,
    rng: np.random.Generator,
    *,
    max_iter: int = 50,
    tol: float = 1e-4,
    eps: float = 0.1,
) -> tuple[np.ndarray, int, bool]:
    """Complex FastICA (Bingham & Hyvarinen 2000), symmetric, ``G(y) = log(eps + y)``.

    Parameters
    ----------
    Z : ndarray
        Whitened complex observations, ``(p, m)`` (``E{z z^H} = I``).
    rng : numpy.random.Generator
        Source of the random initial unmixing.
    max_iter : int
        Iteration cap.
    tol : float
        Convergence when ``max_j |1 - |w_j^new . conj(w_j^old)|| < tol``.
    eps : float
        Constant of the contrast function.

    Returns
    -------
    W : ndarray
        ``(m, m)``, rows ``w_j`` with sources ``y_j = w_j^H z``.
    n_iter : int
        Iterations used.
    converged : bool
        Whether ``tol`` was reached within ``max_iter``.
    """
    p, m = Z.shape

    def orth(W: np.ndarray) -> np.ndarray:
        d, E = np.linalg.eigh(W @ W.conj().T)
        return (E * (1.0 / np.sqrt(np.maximum(d, 1e-300)))) @ E.conj().T @ W

    W = orth(rng.standard_normal((m, m)) + 1j * rng.standard_normal((m, m)))
    for it in range(1, max_iter + 1):
        Y = Z @ W.conj().T  # y_j = w_j^H z
        y2 = np.abs(Y) ** 2
        g = 1.0 / (eps + y2)
        dg = -1.0 / (eps + y2) ** 2
        W_new = (np.conj(Y) * g).T @ Z / p - np.mean(g + y2 * dg, axis=0)[:, None] * W
        W_new = orth(W_new)
        lim = np.max(np.abs(1.0 - np.abs(np.sum(W_new * W.conj(), axis=1))))
        W = W_new
        if lim < tol:
            return W, it, True
    return W, max_iter, False


def logcosh(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """FastICA's ``logcosh`` contrast (``alpha = 1``), as scikit-learn computes it.

    ``G(u) = log cosh(u)``: returns ``g(x) = tanh(x)`` (computed in place in ``x``) and the
    mean of ``g'(x) = 1 - tanh(x)^2`` over each row. The same operations as scikit-learn's
    ``fun="logcosh"``, bit for bit, with the row means taken in one call instead of a Python
    loop over the rows (the loop costs more than the arithmetic on these small fits).

    Parameters
    ----------
    x : ndarray
        Projections ``W z`` of the whitened data, ``(components, points)``; overwritten.

    Returns
    -------
    gx : ndarray
        ``tanh(x)``, ``(components, points)`` (the array ``x``).
    g_x : ndarray
        Row means of ``1 - tanh(x)^2``, ``(components,)``.
    """
    gx = np.tanh(x, out=x)
    d = np.square(gx)  # gx**2
    np.subtract(1.0, d, out=d)
    # np.mean's own arithmetic (a sum, then a division by the count), without its overhead
    return gx, np.add.reduce(d, axis=-1) / x.shape[-1]


def _fastica(channels: int, fun: str, max_iter: int, tol: float, random_state):
    """The scikit-learn ``FastICA`` of the module docstring, set up once for many fits.

    The same estimator as ``FastICA(n_components=channels, algorithm="parallel",
    whiten="unit-variance", fun=fun, whiten_solver="eigh", max_iter=max_iter, tol=tol,
    random_state=random_state)``, with the same results, at less cost per fit: ``logcosh``
    is :func:`logcosh`, and for an integer ``random_state`` the initial unmixing that
    scikit-learn would draw (``RandomState(random_state).normal(size=(channels,
    channels))``, the same for every fit) is drawn once and passed as ``w_init``.
    """
    from sklearn.decomposition import FastICA  # deferred: ~1 s of start-up, only ICA jobs

    w_init = None
    if isinstance(random_state, (int, np.integer)):
        w_init = np.random.RandomState(random_state).normal(size=(channels, channels))
        random_state = None
    return FastICA(
        n_components=channels,
        algorithm="parallel",
        whiten="unit-variance",
        fun=logcosh if fun == "logcosh" else fun,
        whiten_solver="eigh",
        max_iter=max_iter,
        tol=tol,
        w_init=w_init,
        random_state=random_state,
    )


def _sklearn_checks_off():
    """scikit-learn's per-fit checks off: the options were checked by :func:`_check_options`
    and the data by the registry (finite); the checks cost more than these small fits."""
    import sklearn

    return sklearn.config_context(assume_finite=True, skip_parameter_validation=True)


def _check_options(channels, lag_s, dt, domain, fun, max_iter, fit_stride, tol) -> int:
    if int(channels) != channels or channels < 2:
        raise ValueError(f"channels must be an integer >= 2, got {channels}")
    if not (np.isfinite(lag_s) and lag_s >= dt):
        raise ValueError(f"lag_s must be finite and >= dt ({dt} s), got {lag_s}")
    if domain not in DOMAINS:
        raise ValueError(f"domain must be one of {DOMAINS}, got {domain!r}")
    if fun not in FUNS:
        raise ValueError(f"fun must be one of {FUNS}, got {fun!r}")
    if int(max_iter) != max_iter or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter}")
    if not (np.isfinite(tol) and tol >= 0):
        raise ValueError(f"tol must be finite and >= 0, got {tol}")
    if int(fit_stride) != fit_stride or fit_stride < 1:
        raise ValueError(f"fit_stride must be an integer >= 1, got {fit_stride}")
    return int(round(lag_s / dt))


def ica_road(
    a1: np.ndarray,
    dt: float,
    speed: float,
    reference: np.ndarray,
    *,
    channels: int = 4,
    lag_s: float = 0.05,
    domain: str = "time",
    fun: str = "logcosh",
    max_iter: int = 50,
    tol: float = 1e-4,
    random_state: int = 0,
    fit_stride: int = 16,
    fit_band: tuple[float, float] = DEFAULT_BAND,
    select_band: tuple[float, float] = DEFAULT_BAND,
    fit: dict[str, np.ndarray] | None = None,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """ICA sources of the embedded ``a1``, one chosen and scaled against ``reference``.

    Parameters
    ----------
    a1 : ndarray
        Sprung-mass acceleration, m/s^2, ``(samples, n)``.
    dt : float
        Time step, s.
    speed : float
        Speed, m/s.
    reference : ndarray
        Road (m) the source is matched to, ``(samples, n)``: a blind estimate for ``ica``,
        the true road for ``ica_oracle``.
    channels, lag_s, domain, fun, max_iter, tol, random_state, fit_stride, fit_band, select_band
        See docs/modules.md, roadest.estimators.ica (lag in s, bands in cycles/m).
    fit : dict, optional
        The time-domain FastICA fits of these samples: :func:`fit_from_info` of the ``info``
        of an earlier call on the same ``a1`` with the same options. FastICA is then not run
        again, and the result is the same. Only for ``domain="time"``.

    Returns
    -------
    road : ndarray
        m, shape of ``a1``, finite.
    info : dict
        Per-sample ``converged``, ``flag``, ``n_iter``, ``component``, ``scale``,
        ``residual`` (relative weighted misfit to the reference in ``select_band``); for
        ``domain="time"`` also the fit: ``fit_converged`` and the unmixing
        ``unmix_<i>_<j>`` and centre ``center_<j>`` (sources ``(X - center) @ unmix.T``;
        NaN where the fit raised).

    Notes
    -----
    Over 80 lines with its docstring, which lists twelve options; the body (embedding,
    fitting or reusing the fit, choosing and scaling a source) reads as the paper's steps.
    """
    lag = _check_options(channels, lag_s, dt, domain, fun, max_iter, fit_stride, tol)
    channels = int(channels)
    ns, n = a1.shape
    if fit is not None:
        if domain != "time":
            raise ValueError("fit (a stored FastICA fit) is only for domain='time'")
        fit = _check_fit(fit, ns, channels)
    elif domain == "time":
        ica = _fastica(channels, fun, int(max_iter), tol, random_state)
    nfft = scipy.fft.next_fast_len(n, real=True)
    f = _spectral.frequencies(nfft, dt)
    weight = _band_weight_cached(nfft, float(dt), float(speed), tuple(map(float, select_band)))
    road = np.zeros((ns, n))
    info = {
        "converged": np.zeros(ns, bool),
        "flag": np.ones(ns, bool),
        "n_iter": np.zeros(ns, np.int64),
        "component": np.full(ns, -1, np.int64),
        "scale": np.zeros(ns),
        "residual": np.ones(ns),
    }
    if domain == "time":
        if fit is None:
            fit = _time_fits(a1, channels, lag, int(fit_stride), ica, int(max_iter))
        else:
            fit = {**fit, "warned": np.zeros(ns, bool)}  # a stored fit carries its own
        _time_domain(a1, reference, fit, lag, nfft, weight, road, info)
        info["fit_converged"] = info.pop("_fit_converged")
        for i in range(channels):
            info[f"center_{i}"] = fit["center"][:, i]
            for j in range(channels):
                info[f"unmix_{i}_{j}"] = fit["unmix"][:, i, j]
        return road, info
    ref_f = scipy.fft.rfft(reference - reference.mean(axis=-1, keepdims=True), n=nfft, axis=-1)
    fit_bins = (f >= fit_band[0] * speed) & (f <= fit_band[1] * speed)
    for s in range(ns):
        X = embed(a1[s] - a1[s].mean(), channels, lag)  # (n, channels)
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                V = scipy.fft.rfft(X, n=nfft, axis=0)  # (nf, channels)
                obs = V[fit_bins]
                mu = obs.mean(axis=0)
                d, E = np.linalg.eigh((obs - mu).T @ (obs - mu).conj() / obs.shape[0])  # E{v v^H}
                keep = d > 1e-12 * d.max()
                Wh = (E[:, keep] / np.sqrt(d[keep])).conj().T  # z = Wh (v - mu)
                Wc, n_iter, converged = complex_fastica(
                    (obs - mu) @ Wh.T,
                    np.random.default_rng(random_state),
                    max_iter=int(max_iter),
                    tol=tol,
                )
                U = Wc.conj() @ Wh  # y = U v  (eq. 2.5: S = M_unmixing^H V)
                src_f = (V @ U.T).T  # (k, nf)
                sources = scipy.fft.irfft(src_f, n=nfft, axis=-1)[:, :n].T
                src_f = scipy.fft.rfft(sources, n=nfft, axis=0).T  # real sources' spectra
            converged = bool(converged) and not _warned(caught)
            j, coef, resid = select(src_f, ref_f[s], weight)
            est = coef * sources[:, j]
            if not np.all(np.isfinite(est)):
                continue
            road[s] = est
            info["converged"][s] = converged
            info["flag"][s] = not converged
            info["n_iter"][s], info["component"][s] = n_iter, j
            info["scale"][s], info["residual"][s] = coef, resid
        except (ValueError, np.linalg.LinAlgError, FloatingPointError):
            continue
    return road, info


def _warned(caught: list) -> bool:
    """Whether a recorded warning flags the sample (deprecation notices do not)."""
    return any(not issubclass(w.category, _IGNORED_WARNINGS) for w in caught)


def _fit_input(x: np.ndarray, channels: int, lag: int, stride: int) -> np.ndarray:
    """``embed(x, channels, lag)[::stride]``, C-contiguous, without the full embedding."""
    t = np.arange(0, x.shape[-1], stride)[:, None] - lag * np.arange(channels)
    return np.where(t >= 0, x[np.maximum(t, 0)], 0.0)


def _time_fits(a1, channels, lag, stride, ica, max_iter) -> dict[str, np.ndarray]:
    """FastICA fits of every sample's strided embedding (NaN where a fit raised), their
    iterations, convergence, and whether a fit warned (the fit input is gathered directly:
    the full embedding is built once, later, for the choice)."""
    ns = a1.shape[0]
    out = {
        "unmix": np.full((ns, channels, channels), np.nan),
        "center": np.full((ns, channels), np.nan),
        "n_iter": np.zeros(ns, np.int64),
        "fit_converged": np.zeros(ns, bool),
        "warned": np.zeros(ns, bool),
    }
    for s in range(ns):
        X = _fit_input(a1[s] - a1[s].mean(), channels, lag, stride)
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                with _sklearn_checks_off():
                    ica.fit(X)
        except (ValueError, np.linalg.LinAlgError, FloatingPointError):
            continue
        out["unmix"][s], out["center"][s] = ica.components_, ica.mean_
        out["n_iter"][s] = ica.n_iter_
        out["fit_converged"][s] = ica.n_iter_ < max_iter
        out["warned"][s] = _warned(caught)
    return out


def _time_domain(a1, reference, fit, lag, nfft, weight, road, info) -> None:
    """The chosen, scaled source of every sample with a fit, into ``road`` and ``info``
    (``info["_fit_converged"]``: the fit's convergence, any warning counted)."""
    ns, n = a1.shape
    channels = fit["center"].shape[1]
    info["_fit_converged"] = np.zeros(ns, bool)
    buf = np.zeros((channels + 1, n))  # the embedded channels, then the reference
    rows = buf[:channels]
    for s in range(ns):
        unmix, center = fit["unmix"][s], fit["center"][s]
        if not (np.all(np.isfinite(unmix)) and np.all(np.isfinite(center))):
            continue  # the fit raised
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                _embed_rows(a1[s] - a1[s].mean(), channels, lag, out=rows)
                np.subtract(reference[s], reference[s].mean(), out=buf[channels])
                # The sources are (X - center) @ unmix.T (FastICA.transform, also for a
                # stored fit); only the chosen one is formed, after the choice.
                rows -= center[:, None]
                spectra = scipy.fft.rfft(buf, n=nfft, axis=-1)  # (channels + 1, nf)
            converged = bool(fit["fit_converged"][s]) and not (fit["warned"][s] or _warned(caught))
            info["_fit_converged"][s] = converged
            j, coef, resid = select_combination(unmix, spectra, weight)
            est = coef * np.einsum("c,ct->t", unmix[j], rows)  # no BLAS threads
            if not np.all(np.isfinite(est)):
                continue
            road[s] = est
            info["converged"][s] = converged
            info["flag"][s] = not converged
            info["n_iter"][s], info["component"][s] = fit["n_iter"][s], j
            info["scale"][s], info["residual"][s] = coef, resid
        except (ValueError, np.linalg.LinAlgError, FloatingPointError):
            continue


FIT_KEYS = ("n_iter", "fit_converged")
"""Per-sample fit diagnostics a stored fit needs besides ``unmix_<i>_<j>`` and ``center_<j>``."""


def fit_from_info(info: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The stored FastICA fits in ``info`` (an ``ica`` or ``ica_oracle`` info dict, or the
    ``info_*`` columns of its estimates artifact without the prefix) as the ``fit`` argument
    of :func:`ica_road`: ``unmix`` ``(samples, channels, channels)``, ``center``
    ``(samples, channels)``, ``n_iter``, ``fit_converged``; the number of channels is that of
    the stored ``center_<j>`` entries."""
    channels = sum(1 for k in info if k.startswith("center_"))
    need = [f"unmix_{i}_{j}" for i in range(channels) for j in range(channels)] + [
        f"center_{i}" for i in range(channels)
    ]
    missing = [k for k in need + list(FIT_KEYS) if k not in info]
    if not channels or missing:
        raise ValueError(
            f"info holds no FastICA fit: missing {', '.join(missing[:4]) or 'center_0'}"
        )
    ns = len(np.asarray(info["n_iter"]))
    unmix = np.stack([np.asarray(info[k], float) for k in need[: channels * channels]], -1)
    return {
        "unmix": unmix.reshape(ns, channels, channels),
        "center": np.stack([np.asarray(info[k], float) for k in need[channels * channels :]], -1),
        "n_iter": np.asarray(info["n_iter"]).astype(np.int64),
        "fit_converged": np.asarray(info["fit_converged"]).astype(bool),
    }


def _check_fit(fit: dict, ns: int, channels: int) -> dict:
    shapes = {
        "unmix": (ns, channels, channels),
        "center": (ns, channels),
        "n_iter": (ns,),
        "fit_converged": (ns,),
    }
    for key, shape in shapes.items():
        if key not in fit or np.shape(fit[key]) != shape:
            raise ValueError(
                f"fit[{key!r}] must have shape {shape} (one fit per sample, {channels} channels), got {np.shape(fit.get(key))}"
            )
    return fit


def _blind_reference(
    a1: np.ndarray, dt: float, speed: float, car: QuarterCar, reference: str
) -> np.ndarray:
    if reference not in REFERENCES:
        raise ValueError(f"reference must be one of {REFERENCES}, got {reference!r}")
    if reference == "wiener":
        from .wiener import wiener_road

        return wiener_road(a1, dt, speed, car)[0]
    from .kalman import kalman_road

    return kalman_road(a1, dt, speed, car)[0]


@register("ica", sensors=("a1",))
def ica(observed, dt, speed, car, truth=None, *, reference: str = "wiener", **options):
    """Blind ICA: the source is chosen, signed and scaled against the nominal model's estimate."""
    a1 = observed["a1"]
    ref = _blind_reference(a1, dt, speed, car, reference)
    return ica_road(a1, dt, speed, ref, **options)


@register("ica_oracle", sensors=("a1",), oracle=True, fit_from="ica")
def ica_oracle(observed, dt, speed, car, truth=None, fit=None, **options):
    """ORACLE: the paper's ICA with the source chosen, signed and scaled by the true road.

    ``fit``: ``ica``'s info for the same recordings, with the same options; its FastICA
    fits (:func:`fit_from_info`) are reused instead of fitting again. The fit never sees the
    road, only the choice does.
    """
    return ica_road(
        observed["a1"], dt, speed, truth, fit=None if fit is None else fit_from_info(fit), **options
    )
