"""``adaptive``: identify the real vehicle from the recording, then rebuild the road.

docs/modules.md (roadest.estimators.adaptive) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .. import iso8608, vehicle
from . import _adaptive_filter as filt
from . import _adaptive_ident as ident
from . import _adaptive_model as model
from . import register

ORDER = ("a1", "a2", "deflection")
FIT_LOW_HZ = 0.3
"""Lowest frequency of the likelihood fit, Hz (below it a 10 s run holds a few bins only)."""
FIT_TOP = 0.25
"""Highest frequency of the likelihood fit, fraction of the sampling rate (a logger's
anti-alias filter acts above about 0.4 of it)."""
FIT_TOP_CYCLES = iso8608.ISO_BAND[1]
"""Highest spatial frequency of the likelihood fit, cycles/m (the top of the ISO band)."""
RATIO_BAND_HZ = (0.5, 20.0)
"""Band of the suspension-ratio least squares, Hz."""
PLAUSIBLE = (1.0 / 3.0, 3.0)
"""Identified m1, k1, c1 outside this factor range of the nominal car are flagged."""
RANGE_KEYS = ("m1_over_nominal", "body_frequency_hz", "damping_ratio")
"""The physical ranges (:data:`roadest.vehicle.PHYSICAL_RANGES`) in the order of the search's
physical coordinates ``(log m1, log k1/m1, log(c1 / sqrt(k1 m1)))``."""
HELD_NAMES = ("m1", "body_frequency", "damping_ratio")
"""Names of those coordinates in ``info["bound"]`` and ``info["fallback"]``."""
SD_NAMES = ("m1", "body_frequency_hz", "damping_ratio")
"""``info["<name>_sd_pct"]``: the relative standard deviation (%) of each identified
quantity (:func:`_adaptive_ident.car_sd`; NaN where held at the nominal car's value)."""
BOUND_TOL = 1e-3
"""A coordinate within this (in its log) of its range's end has ended on the bound."""
CAR_PRIOR_KEYS = ("m1", "k1", "c1")
DEFAULT_CAR_PRIOR = {"m1": 1.0, "k1": 1.0, "c1": 1.0}
"""The default prior: each of m1, k1, c1 known to within a factor 2 (one standard deviation
of its log is ln 2). Weak beside the likelihood where the data say something (m1 rms 4 to 9 %
on in-model runs), it decides where they say nothing (a1 alone on a real road)."""
M1_GRID = (0.3, 3.0, 9)
"""Grid of m1 / m1_nominal of step 3: from, to, points (geometric)."""
CONVEX_GRID = (0.5, 2.0, 5)
"""Grid of the convex prior's m1 search, around the slope fit's m1: from, to, points."""
A1_ONLY_GRID = np.geomspace(0.4, 2.5, 5)
"""Grid of factors for each of m1, p and q when a1 is the only sensor."""
PENALTY_SCALE = (0.0, 2.0, 2.25)
"""What the iso, slope and convex priors cost, in units of one BIC parameter (ln(bins) / 2):
the free slope must buy its one extra parameter twice over, the curvature a quarter more.
Measured on the default study's stored samples (docs/adaptive.md): at 1.0 (plain BIC) the
slope prior won on a few in-model (w = 2) samples and raised three cells' worst error by
0.8 to 1.4 points over the former w = 2 estimator; at 2.0 no in-model cell's mean or max is
worse than the former's by more than 0.06 / 0.43 points, and the realism roads (w = 1.5, 2.5,
3) are unchanged to the printed digit (their slopes win by far more)."""
REACH = 3.0
"""A candidate prior is polished where its unpolished score is within this of the slope's
(polishing lowers a value by a few units at most: its start is already a profiled fit)."""
ASYMMETRY_SIGNIFICANCE = 3.0
"""The damper asymmetry is used where it exceeds this many standard errors ..."""
ASYMMETRY_MIN_RATIO = 1.25
"""... and makes rebound and compression differ by more than this factor (passenger cars: 2
to 4; below it the internal force changes the road by little, docs/adaptive.md)."""
ASYMMETRY_ITERS = 2
"""Passes of the asymmetric-damper correction (deflection rate, fit, force removed)."""
PRIORS = ("auto",) + model.PRIOR_KINDS
STATED_CONFLICT = 1.96
"""A stated mass is held unless the recording's own m1 (its likelihood tempered by the
road's misfit) differs from it by more than this many standard deviations of their
difference (a two-sided 5 % test of the statement against the recording)."""
FALLBACKS = ("nominal", "bound")
FALLBACK = "bound"
"""Where a coordinate whose search ended on a physical bound is held (with the wheel's
sensors; with a1 alone the whole car is the nominal one): at the nominal car's value, or
on the bound itself (docs/adaptive.md measures both)."""


def _kind_code(kind: str) -> int:
    return model.PRIOR_KINDS.index(kind)


def prior_from_car_fields(fields: Mapping) -> dict[str, float]:
    """The car prior (``adaptive``'s ``car_prior`` option) from a car mapping's uncertainty
    keys.

    Parameters
    ----------
    fields : mapping
        A car file's keys; ``m1_uncertainty_pct``, ``k1_uncertainty_pct`` and
        ``c1_uncertainty_pct`` (each a number > 0, %: one standard deviation of what the user
        knows, e.g. 10 for a weighed car's m1) are read, every other key is ignored.

    Returns
    -------
    dict
        ``{"m1": 0.10, ...}``: relative uncertainties as fractions, only for the keys given
        (the others keep :data:`DEFAULT_CAR_PRIOR`'s).
    """
    out = {}
    for name in CAR_PRIOR_KEYS:
        key = f"{name}_uncertainty_pct"
        if key not in fields:
            continue
        v = fields[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0):
            raise ValueError(f"{key} must be a number > 0 (%), got {v!r}")
        out[name] = float(v) / 100.0
    return out


def _car_prior(car, car_prior: Mapping | None) -> ident.CarPrior:
    """The Gaussian prior on log(m1, k1, c1) around the nominal car; the standard deviation
    of each log is ln(1 + u) for a relative uncertainty u (inf: no prior on it)."""
    given = {} if car_prior is None else dict(car_prior)
    unknown = sorted(set(given) - set(CAR_PRIOR_KEYS))
    if unknown:
        raise ValueError(f"car_prior keys must be among {CAR_PRIOR_KEYS}, got {unknown}")
    rel = {**DEFAULT_CAR_PRIOR, **given}
    for k, v in rel.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0):
            raise ValueError(
                f"car_prior[{k!r}] must be a relative uncertainty > 0 (0.15 = 15 %, inf for none), got {v!r}"
            )
    centre = np.log([float(getattr(car, k)) for k in CAR_PRIOR_KEYS])
    return ident.CarPrior(centre, [math.log1p(rel[k]) for k in CAR_PRIOR_KEYS])


def physical_bounds(car, ranges: Mapping | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the search in its physical coordinates ``(log m1, log p, log(2 zeta))``.

    Parameters
    ----------
    car : QuarterCar
        The nominal car (scalar fields); it must lie inside the ranges.
    ranges : mapping, optional
        Overrides of :data:`roadest.vehicle.PHYSICAL_RANGES` (same keys, ``(low, high)``).

    Returns
    -------
    lower, upper : ndarray
        ``(3,)`` each.
    """
    r = {**vehicle.PHYSICAL_RANGES, **({} if ranges is None else dict(ranges))}
    unknown = sorted(set(r) - set(RANGE_KEYS))
    if unknown:
        raise ValueError(f"ranges keys must be among {RANGE_KEYS}, got {unknown}")
    for k in RANGE_KEYS:
        lo, hi = r[k]
        if not (0 < lo < hi < math.inf):
            raise ValueError(f"ranges[{k!r}] must be (low, high) with 0 < low < high, got {r[k]!r}")
    m1, k1, c1 = (float(getattr(car, k)) for k in ("m1", "k1", "c1"))
    nominal = {
        "m1_over_nominal": 1.0,
        "body_frequency_hz": math.sqrt(k1 / m1) / (2 * math.pi),
        "damping_ratio": c1 / (2 * math.sqrt(k1 * m1)),
    }
    for k in RANGE_KEYS:
        if not r[k][0] <= nominal[k] <= r[k][1]:
            raise ValueError(
                f"the nominal car's {k} = {nominal[k]:.3g} is outside its physical range "
                f"{r[k][0]:g} to {r[k][1]:g} (roadest.vehicle.PHYSICAL_RANGES; pass ranges=)"
            )

    def coords(i):
        m, f, z = (r[k][i] for k in RANGE_KEYS)
        return np.log([m * m1, (2 * math.pi * f) ** 2, 2 * z])

    return coords(0), coords(1)


class _Identification:
    """Steps 2-4 on one set of spectra (all samples of a batch, or a subset)."""

    def __init__(
        self, Z, f, dt, speed, car, warp, iters, prior, m1_known=False, bounds=None,
        car_prior=None, stated=False, hold=None,
    ):  # fmt: skip
        self.sensors = [s for s in ORDER if s in Z]
        self.f, self.dt, self.speed, self.iters, self.prior = f, dt, speed, iters, prior
        self.m1_known = m1_known
        self.fixed = (0,) if m1_known else ()  # theta columns held in every polish
        self.m2, self.k2 = float(car.m2), float(car.k2)
        self.c2 = float(getattr(car, "c2", 0.0))
        self.nominal = np.log(
            [float(car.m1), float(car.k1) / float(car.m1), float(car.c1) / float(car.m1)]
        )
        self.s = model.s_grid(f, dt, warp)
        self.fit = (f >= max(FIT_LOW_HZ, iso8608.ISO_BAND[0] * speed)) & (
            f <= min(FIT_TOP_CYCLES * speed, FIT_TOP / dt)
        )
        if self.fit.sum() < 16:
            raise ValueError(
                f"the run is too short: the fit band holds {self.fit.sum()} FFT bins (need "
                ">= 16); record longer"
            )
        self.ratio = self.fit & (f >= RATIO_BAND_HZ[0]) & (f <= RATIO_BAND_HZ[1])
        self.L = model.log_n(f[self.fit], speed)
        self.blocks = ident.block_ids(f[self.fit])
        self.lower, self.upper = physical_bounds(car) if bounds is None else bounds
        self.car_prior = _car_prior(car, None) if car_prior is None else car_prior
        # A mass the user states (car_prior["m1"]) is held unless the recording, its
        # likelihood tempered by the road prior's misfit, knows it better and contradicts it.
        self.stated = bool(stated) and len(self.sensors) > 1 and not m1_known
        self.hold = FALLBACK if hold is None else hold

    def whittle(self, Z, N):
        Zf = {k: np.compress(self.fit, Z[k], axis=-1) for k in self.sensors}
        return ident.Whittle(
            Zf, N, self.s[self.fit], self.L, self.speed, self.m2, self.k2, self.c2, self.blocks,
            self.car_prior,
        )  # fmt: skip

    def clip(self, theta):
        """``theta`` moved into the physical ranges (in their coordinates)."""
        return ident.from_physical(np.clip(ident.to_physical(theta), self.lower, self.upper))

    def at_bound(self, theta):
        """Per sample and physical coordinate: -1 on the lower bound, 1 on the upper, else 0
        (a held coordinate, m1 with ``m1_known``, never)."""
        u = ident.to_physical(theta)
        side = np.where(
            u <= self.lower + BOUND_TOL, -1, np.where(u >= self.upper - BOUND_TOL, 1, 0)
        )
        side[:, list(self.fixed)] = 0
        return side

    def polish(self, like, theta, beta, kind, fixed=()):
        return ident.polish(
            like, theta, beta, kind, self.lower, self.upper, self.iters,
            fixed=tuple(sorted(set(fixed) | set(self.fixed))), physical=True,
        )  # fmt: skip

    def start_level(self, like, theta):
        """log Gd(n0) that explains a1's power in the fit band with the car ``theta``."""
        h = like.responses(theta)["a1"]
        X, off = model.design(like.L, "iso", self.speed)
        shape = like.K * np.exp(off)
        excess = np.sum(np.abs(like.Z["a1"]) ** 2 - like.N["a1"][:, None], -1)
        return np.log(np.maximum(excess / np.sum(np.abs(h) ** 2 * shape, -1), 1e-30))[:, None]

    def _polish_rows(self, like, rows, theta, beta, kind, b):
        """Polish ``rows`` only; the others get an infinite value (never chosen)."""
        th, be, val, conv = _unused(b)
        if rows.size:
            t, e, v, c = self.polish(like.take(rows), theta[rows], beta[rows], kind)
            th[rows], be[rows], val[rows], conv[rows] = t, model.extend_prior(e, "convex"), v, c
        return th, be, val, conv

    def run(self, Z, N, leak=None):
        """Identify per sample; returns the fit (:class:`_Fit`: theta (log m1, p, q), beta (3
        columns), kind codes, value, converged, the families' weights) and the likelihood."""
        like = self.whittle(Z, N)
        theta, beta = self._start(like, Z, N, leak)
        fit = self._choose_family(like, theta, beta)
        if self.stated:
            like = self._hold_stated(like, Z, N, leak, fit)
        self.fall_back(like, fit)
        return fit, like

    def _hold_stated(self, like, Z, N, leak, fit):
        """The stated mass: held unless the recording contradicts it.

        The likelihood's weight in m1 comes from its misfit
        (:func:`_adaptive_ident.m1_misfit`, with the untempered information ``H``). The
        likelihood's own m1 (the fit's, with the stated prior's pull taken out,
        ``lm1_s + (lm1 - lm1_s)(H + P) / H``, ``P`` the prior's precision) and the stated one
        differ by ``z`` standard deviations of their difference, ``sqrt(1 / (w H) + 1 / P)``.
        The recording says otherwise where it knows m1 better than the statement
        (``w H > P``) and contradicts it (``z`` above :data:`STATED_CONFLICT`): there m1 is
        identified with the likelihood tempered by its weight (the prior on log m1
        tightened by ``1 / w``); elsewhere m1 is held at the stated value and the rest
        polished again. Sets ``fit.m1_weight``, ``fit.m1_conflict`` (``z``), ``fit.m1_ratio``
        (``w H / P``) and ``fit.stated``; returns the tempered likelihood."""
        weight, info = ident.m1_misfit(like, fit.theta, fit.beta, fit.codes)
        tempered = like.with_prior(self.car_prior.tightened(1.0 / weight))
        P = float(self.car_prior.precision[0])
        centre = self.car_prior.centre[0]
        ok = np.isfinite(info) & (info > 0)
        H = np.where(ok, info, 1.0)
        own = centre + (fit.theta[:, 0] - centre) * (H + P) / H
        z = np.abs(own - centre) / np.sqrt(1.0 / (weight * H) + 1.0 / P)
        z = np.where(ok, z, 0.0)  # no curvature: the recording says nothing of m1
        ratio = np.where(ok, weight * H / P, 0.0)
        stated = (z <= STATED_CONFLICT) | (ratio < 1.0)
        rows = np.flatnonzero(~stated & (weight < 1.0))
        if rows.size:
            sub_like = tempered.take(rows)
            th, be = self._start(sub_like, _take(Z, rows), _take(N, rows),
                                 None if leak is None else leak[rows])  # fmt: skip
            fit.assign(rows, self._choose_family(sub_like, th, be))
        fit.m1_weight, fit.m1_conflict, fit.m1_ratio, fit.stated = weight, z, ratio, stated
        rows = np.flatnonzero(fit.stated)
        if rows.size:
            theta = fit.theta[rows].copy()
            theta[:, 0] = centre
            self._polish_held(tempered, fit, rows, theta, np.array([True, False, False]))
        return tempered

    def _polish_held(self, like, fit, rows, theta, held):
        """Polish the samples ``rows`` from ``theta`` in their chosen family with the
        physical coordinates ``held`` (``(3,)`` or ``(rows, 3)`` bool) fixed; ``fit``
        updated in place (the model average dropped for them)."""
        held = np.broadcast_to(held, (rows.size, 3))
        pattern = fit.codes[rows] * 8 + held @ np.array([1, 2, 4])
        for key in np.unique(pattern):
            sub = np.flatnonzero(pattern == key)
            r = rows[sub]
            code = int(fit.codes[r[0]])
            k = code + 1
            th, be, va, cv = self.polish(
                like.take(r), theta[sub], fit.beta[r, :k], model.PRIOR_KINDS[code],
                tuple(np.flatnonzero(held[sub[0]])),
            )  # fmt: skip
            fit.theta[r], fit.beta[r, :k], fit.value[r], fit.converged[r] = th, be, va, cv
        fit.only_chosen(rows)

    def _start(self, like, Z, N, leak):
        """The car and road prior the polish starts from: with the wheel's sensors the
        road-free suspension ratios and an m1 grid search; with a1 alone a grid over m1, p
        and q (:data:`A1_ONLY_GRID`)."""
        b = next(iter(Z.values())).shape[0]
        nominal = np.tile(self.nominal, (b, 1))
        beta = self.start_level(like, nominal)
        first = "iso" if self.prior == "iso" else "slope"
        if len(self.sensors) == 1:
            g = np.log(A1_ONLY_GRID)
            best = np.full(b, np.inf)
            theta = nominal.copy()
            for a in [0.0] if self.m1_known else g:
                for c in g:
                    for d in g:
                        cand = self.clip(nominal + [a, c, d])
                        bi, val = like.profile_prior(*like.stats(cand), beta.copy(), "iso")
                        val = val + like.penalty(cand)
                        better = val < best
                        best = np.where(better, val, best)
                        theta = np.where(better[:, None], cand, theta)
                        beta = np.where(better[:, None], bi, beta)
            return theta, model.extend_prior(beta, first)
        ratios = ident.ratio_fit(Z, N, self.s, self.ratio, *np.exp(self.nominal[1:]), leak=leak)
        p, q = self._clip_ratios(*ratios[:2])
        lo, hi, k = M1_GRID
        beta = model.extend_prior(beta, first)
        if self.m1_known:
            lm1 = np.full(b, self.nominal[0])
            th0 = np.column_stack([lm1, np.log(p), np.log(q)])
            beta, _ = like.profile_prior(*like.stats(th0), beta, first)
        else:
            lm1, beta, _ = ident.search_m1(
                like,
                p,
                q,
                beta,
                first,
                max(self.nominal[0] + np.log(lo), self.lower[0]),
                min(self.nominal[0] + np.log(hi), self.upper[0]),
                k,
            )
        return np.column_stack([lm1, np.log(p), np.log(q)]), beta

    def _choose_family(self, like, theta, beta):
        """Polish the start in the first prior family, then the others where they can win,
        and choose per sample by the penalised score (:data:`PENALTY_SCALE`); the families'
        weights are kept for the model average."""
        b = theta.shape[0]
        first = "iso" if self.prior == "iso" else "slope"
        th, be, val, conv = self.polish(like, theta, beta, first)
        cands = {}
        if self.prior in ("auto", first):
            cands[first] = (th, model.extend_prior(be, "convex"), val, conv)
        penalty = 0.5 * np.log(self.fit.sum())  # BIC: each prior parameter costs ln(bins) / 2
        if self.prior == "auto":
            # w = 2 is polished only where it can win: its value with the slope fit's car (an
            # upper bound of its optimum) within reach of the slope's score.
            _, near = like.profile_prior(*like.stats(th), be[:, :1].copy(), "iso")
            near = near + like.penalty(th)
            rows = np.flatnonzero(near <= val + penalty * PENALTY_SCALE[1] + REACH)
            cands["iso"] = self._polish_rows(like, rows, th, be[:, :1], "iso", b)
        if self.prior in ("auto", "convex"):
            cands["convex"] = self._convex(like, th, be, val, penalty)
        # All three families in PRIOR_KINDS order (absent or unpolished: infinite score).
        score = np.full((b, 3), np.inf)
        thetas, betas = np.zeros((b, 3, 3)), np.zeros((b, 3, 3))
        vals, convs = np.full((b, 3), np.inf), np.zeros((b, 3), bool)
        for kd, (t_, b_, v_, c_) in cands.items():
            j = _kind_code(kd)
            score[:, j] = v_ + penalty * PENALTY_SCALE[j]
            thetas[:, j], betas[:, j], vals[:, j], convs[:, j] = t_, b_, v_, c_
        pick = np.argmin(score, axis=1)
        rel = score - score[np.arange(b), pick][:, None]
        weights = np.where(np.isfinite(rel), np.exp(-np.minimum(rel, 700.0)), 0.0)
        weights /= weights.sum(axis=1, keepdims=True)
        r = np.arange(b)
        fit = _Fit(thetas[r, pick], betas[r, pick], pick, vals[r, pick], convs[r, pick])
        fit.weights, fit.thetas, fit.betas = weights, thetas, betas
        return fit

    def _convex(self, like, th, be, val, penalty):
        """The convex family's candidate: its own m1 search from the slope fit (the curvature
        often starts against its bound, where a local step cannot trade m1 against c), then
        polished where the curvature can pay for itself."""
        b = th.shape[0]
        start = model.extend_prior(be, "convex")
        th_c = th
        if len(self.sensors) > 1 and not self.m1_known:
            lo, hi, k = CONVEX_GRID
            lm1, start, vc = ident.search_m1(
                like,
                np.exp(th[:, 1]),
                np.exp(th[:, 2]),
                start,
                "convex",
                np.maximum(th[:, 0] + np.log(lo), self.lower[0]),
                np.minimum(th[:, 0] + np.log(hi), self.upper[0]),
                k,
            )
            th_c = np.column_stack([lm1, th[:, 1:]])
        else:
            vc = like(th_c, start, "convex")
        rows = np.arange(b)
        if self.prior == "auto":
            gain = val + penalty * PENALTY_SCALE[1] - (vc + penalty * PENALTY_SCALE[2])
            rows = np.flatnonzero(gain > -REACH)
        return self._polish_rows(like, rows, th_c, start, "convex", b)

    def _clip_ratios(self, p, q):
        th = self.clip(np.column_stack([np.full(p.size, self.nominal[0]), np.log(p), np.log(q)]))
        return np.exp(th[:, 1]), np.exp(th[:, 2])

    def fall_back(self, like, fit):
        """Where the search ended on a physical bound: hold that coordinate at the nominal
        car's value and polish the rest again (the chosen prior family only), until no free
        coordinate is on a bound (all three held: the nominal car). With a1 alone, where
        every coordinate comes from the shape of one spectrum, all three are held at once. Sets ``fit.bound`` (the
        side per coordinate of the first search) and ``fit.held``."""
        b = fit.theta.shape[0]
        fit.bound = self.at_bound(fit.theta)
        fit.held = np.zeros((b, 3), bool)
        new = fit.bound != 0
        if len(self.sensors) == 1:  # a1 alone: nothing is road-free, one failure fails all
            new = np.repeat(new.any(axis=1, keepdims=True), 3, axis=1)
        nominal_u = ident.to_physical(self.nominal[None])[0]
        # With a1 alone the whole nominal car; else per :data:`FALLBACK`.
        at_nominal = len(self.sensors) == 1 or self.hold == "nominal"
        for _ in range(3):
            rows = np.flatnonzero(new.any(axis=1))
            if not rows.size:
                break
            fit.held[rows] |= new[rows]
            u = ident.to_physical(fit.theta[rows])
            if at_nominal:
                u = np.where(new[rows], nominal_u, u)
            else:  # held where the search ended: on the bound
                fit.held_at_bound[rows] |= new[rows]
            self._polish_held(like, fit, rows, ident.from_physical(u), fit.held[rows])
            new = (self.at_bound(fit.theta) != 0) & ~fit.held


class _Fit:
    """Per-sample identification: the chosen family's car, prior, kind code, value and
    convergence, and (``weights``, ``thetas``, ``betas``) of all three families for the
    model average."""

    def __init__(self, theta, beta, codes, value, converged):
        self.theta, self.beta, self.codes = theta, beta, codes
        self.value, self.converged = value, converged.astype(bool)
        b = theta.shape[0]
        self.weights = np.zeros((b, 3))
        self.weights[np.arange(b), codes] = 1.0
        self.thetas = np.repeat(theta[:, None], 3, 1)
        self.betas = np.repeat(beta[:, None], 3, 1)
        self.bound = np.zeros((b, 3), int)  # side of a physical bound the search ended on
        self.held = np.zeros((b, 3), bool)  # coordinates held by the fallback
        self.held_at_bound = np.zeros((b, 3), bool)  # ... of them, held on the bound
        self.m1_weight = np.ones(b)  # the likelihood's weight in m1 (a stated mass)
        self.m1_conflict = np.zeros(b)  # the recording's m1 against the stated one, in sd
        self.m1_ratio = np.zeros(b)  # its tempered information over the statement's
        self.stated = np.zeros(b, bool)  # m1 held at the stated mass

    _FIELDS = (
        "theta", "beta", "codes", "value", "converged", "weights", "thetas", "betas", "bound",
        "held", "held_at_bound", "m1_weight", "m1_conflict", "m1_ratio", "stated",
    )  # fmt: skip

    def copy(self) -> _Fit:
        return self.subset(slice(None))

    def subset(self, rows) -> _Fit:
        """The fit of the samples ``rows`` only (a copy)."""
        out = object.__new__(_Fit)
        for k in self._FIELDS:
            setattr(out, k, getattr(self, k)[rows].copy())
        return out

    def assign(self, rows, other):
        """Overwrite the samples ``rows`` with another fit of those samples."""
        for k in self._FIELDS:
            getattr(self, k)[rows] = getattr(other, k)

    def only_chosen(self, rows=None):
        """Drop the model average (the chosen family gets weight 1), for ``rows`` or all."""
        rows = np.arange(self.theta.shape[0]) if rows is None else rows
        self.weights[rows] = 0.0
        self.weights[rows, self.codes[rows]] = 1.0
        self.thetas[rows, self.codes[rows]] = self.theta[rows]
        self.betas[rows, self.codes[rows]] = self.beta[rows]


def _average_posterior(grid, N, idn, fit, phi=None):
    """Road and deflection spectra averaged over the prior families with weights
    ``fit.weights`` (Bayesian model averaging; a family below 1e-4 is skipped)."""
    R = np.zeros((fit.theta.shape[0], grid.f.size), dtype=complex)
    D = np.zeros_like(R)
    W = np.where(fit.weights > 1e-4, fit.weights, 0.0)
    W /= W.sum(axis=1, keepdims=True)
    for j in range(3):
        rows = np.flatnonzero(W[:, j] > 0)
        if not rows.size:
            continue
        w = W[rows, j]
        Rj, Dj = _posterior(
            grid.take(rows), _take(N, rows), idn, fit.thetas[rows, j], fit.betas[rows, j],
            None if phi is None else phi[rows],
        )  # fmt: skip
        R[rows] += w[:, None] * Rj
        D[rows] += w[:, None] * Dj
    return R, D


def _describe(per_coordinate: np.ndarray, text) -> np.ndarray:
    """Per sample, the coordinates that are non-zero in ``per_coordinate`` ``(samples, 3)``
    named (:data:`HELD_NAMES`) by ``text(name, value)`` and joined by commas ("" for none)."""
    return np.array(
        [
            ", ".join(text(n, v) for n, v in zip(HELD_NAMES, row) if v)
            for row in per_coordinate.tolist()
        ],
        dtype=object,
    )


def _unused(b):
    return (np.zeros((b, 3)), np.zeros((b, 3)), np.full(b, np.inf), np.zeros(b, bool))


def _posterior(grid, N, ident_, theta, beta, phi=None):
    e = np.exp(theta)
    return filt.posterior(
        grid, N, e[:, 0], e[:, 1], e[:, 2], ident_.m2, ident_.k2, ident_.c2, beta, "convex", phi
    )


def _m1_column(rows_held: np.ndarray) -> np.ndarray:
    """``(samples, 3)`` bool: m1's column set where ``rows_held``."""
    out = np.zeros((rows_held.size, 3), bool)
    out[:, 0] = rows_held
    return out


def _take(d: dict, rows) -> dict:
    return {k: v[rows] for k, v in d.items()}


def _batch(
    obs, dt, speed, car, iters, prior, warp, events, asymmetry, m1_known, bounds, cprior,
    stated=False, hold=None,
):  # fmt: skip
    """Steps 1-7 of the module docstring on one batch ``{sensor: (samples, n)}``."""
    sensors = [s for s in ORDER if s in obs]
    obs = {s: obs[s] for s in sensors}
    b = obs["a1"].shape[0]
    Z, f = ident.spectra(obs, dt)
    idn = _Identification(
        Z, f, dt, speed, car, warp, iters, prior, m1_known, bounds, cprior, stated, hold
    )
    N = ident.noise_psds(obs, Z, f, dt, speed, idn.fit)
    dead = np.any([np.all(Z[s] == 0, axis=-1) for s in sensors], axis=0)
    leak = ident.window_leak(obs["deflection"], dt) if "deflection" in obs else None
    fit, like = idn.run(Z, N, leak)

    grid = filt.Grid(obs, dt, speed, warp)
    R, D = _average_posterior(grid, N, idn, fit)
    mask = np.ones((b, grid.n))
    found = np.zeros(b, dtype=int)
    if events:
        mask, found, R, D = _leave_out_events(obs, dt, Z, N, leak, idn, fit, grid, R, D)
    delta = np.zeros(b)
    if asymmetry and "deflection" in sensors:
        delta, R, D = _remove_asymmetry(dt, Z, N, leak, idn, fit, grid, mask, R, D)
    info = _info(
        fit,
        idn,
        car,
        delta,
        found,
        dead,
        ident.car_sd(like, fit.theta, fit.beta, fit.codes, fit.held | _m1_column(fit.stated)),
    )
    return grid.series(R), info


def _leave_out_events(obs, dt, Z, N, leak, idn, fit, grid, R, D):
    """Step 5: where the first road holds discrete events (:func:`_adaptive_filter.event_mask`),
    identify again on the spectra with them masked (``Z``, ``leak`` and ``fit`` updated in
    place); returns the mask, the events found per sample and the posterior road and
    deflection."""
    mask, found = filt.event_mask(grid, R)
    rows = np.flatnonzero(found)
    if rows.size:
        Zm, _ = ident.spectra(_take(obs, rows), dt, mask[rows])
        Nm = _take(N, rows)  # the noise floors of the whole run
        lm = None
        if leak is not None:
            lm = ident.window_leak(obs["deflection"][rows], dt, mask[rows])
            leak[rows] = lm
        sub, _ = idn.run(Zm, Nm, lm)
        fit.assign(rows, sub)
        for k in Z:
            Z[k][rows] = Zm[k]
        R[rows], D[rows] = _average_posterior(grid.take(rows), Nm, idn, sub)
    return mask, found, R, D


def _remove_asymmetry(dt, Z, N, leak, idn, fit, grid, mask, R, D):
    """Step 6: identify an asymmetric damper's internal force from the deflection rate's
    magnitude and remove its response, :data:`ASYMMETRY_ITERS` times (``fit`` updated in
    place); returns the force coefficient per sample (N s/m over m1; 0 where not significant)
    and the posterior road and deflection."""
    from scipy import signal as sps

    sensors = list(Z)
    b = fit.theta.shape[0]
    delta = np.zeros(b)
    before = fit.copy()
    n_id = ident.fast_length(grid.n)
    window = sps.windows.tukey(n_id, ident.TUKEY_ALPHA) * mask[:, :n_id]
    wscale = np.sqrt(2.0 * dt / np.sum(window**2, axis=-1, keepdims=True))
    for _ in range(ASYMMETRY_ITERS):
        rate = np.abs(grid.series(grid.s * D))
        rate -= rate.mean(axis=-1, keepdims=True)
        Phi = model.rfft(rate[:, :n_id] * window) * wscale
        p, q, d_, se = ident.ratio_fit(
            Z, N, idn.s, idn.ratio, *np.exp(idn.nominal[1:]), extra=Phi, leak=leak
        )
        c1 = np.exp(fit.theta[:, 2])  # c1 / m1
        big = np.abs(d_) > c1 * (ASYMMETRY_MIN_RATIO - 1.0) / (ASYMMETRY_MIN_RATIO + 1.0)
        significant = (np.abs(d_) > ASYMMETRY_SIGNIFICANCE * se) & big
        delta = np.where(significant, d_, 0.0)
        rows = np.flatnonzero(significant)
        if not rows.size:
            break
        # Spectra with the internal force's response removed, then identify again (the
        # chosen prior family only).
        e = np.exp(fit.theta[rows])
        _, G = model.transfer(
            e[:, 0], e[:, 1], e[:, 2], idn.m2, idn.k2, idn.c2, idn.s, sensors, force=True
        )
        Zc = {k: Z[k][rows] - G[k] * (delta[rows, None] * Phi[rows]) for k in sensors}
        th0 = fit.theta[rows].copy()
        th0[:, 1], th0[:, 2] = np.log(p[rows]), np.log(q[rows])
        th0 = idn.clip(th0)
        like_c = idn.whittle(Zc, _take(N, rows))
        if idn.stated:
            like_c = like_c.with_prior(idn.car_prior.tightened(1.0 / fit.m1_weight[rows]))
        kinds = fit.codes[rows] * 2 + fit.stated[rows]
        for key in np.unique(kinds):
            sub = np.flatnonzero(kinds == key)
            code = key // 2
            kind = model.PRIOR_KINDS[code]
            k = code + 1
            # p and q stay those of the road-free fit with the |d'| regressor: the
            # likelihood would trade a softer spring for what is left of the force; a
            # stated mass held stays held.
            held = tuple(np.flatnonzero(fit.held[rows[sub]].any(axis=0))) + (
                (0,) if key % 2 else ()
            )
            th, be, va, cv = idn.polish(
                like_c.take(sub), th0[sub], fit.beta[rows[sub], :k], kind, (1,) + held
            )
            r = rows[sub]
            fit.theta[r], fit.beta[r, :k], fit.value[r], fit.converged[r] = th, be, va, cv
        fit.only_chosen(rows)
        # A correction that ends on a physical bound is not kept: that sample keeps its
        # linear identification (no asymmetry).
        lost = np.flatnonzero(np.any((idn.at_bound(fit.theta) != 0) & ~fit.held, axis=1))
        if lost.size:
            fit.assign(lost, before.subset(lost))
            delta[lost] = 0.0
        phi = grid.spectrum(delta[:, None] * rate)
        R, D = _average_posterior(grid, N, idn, fit, phi)
    return delta, R, D


def _info(fit, idn, car, delta, found, dead, sd) -> dict:
    """The per-sample ``info`` of :func:`adaptive` (its docstring) from the final fit; ``sd``
    the relative standard deviations of the car (:func:`_adaptive_ident.car_sd`), ``(b, 3)``."""
    theta, beta, codes = fit.theta, fit.beta, fit.codes
    b = theta.shape[0]
    sd = 100.0 * sd
    m1 = np.exp(theta[:, 0])
    k1 = np.exp(theta[:, 1]) * m1
    c1 = np.exp(theta[:, 2]) * m1
    nominal = np.array([float(car.m1), float(car.k1), float(car.c1)])
    factors = np.column_stack([m1, k1, c1]) / nominal
    implausible = np.any((factors < PLAUSIBLE[0]) | (factors > PLAUSIBLE[1]), axis=1)
    c_delta = delta * m1
    source = np.where(
        fit.held[:, 0],
        np.where(fit.held_at_bound[:, 0], "bound", "nominal"),
        np.where(fit.stated, "stated", "known" if idn.m1_known else "identified"),
    ).astype(object)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(c1 > np.abs(c_delta), (c1 + c_delta) / (c1 - c_delta), np.inf)
    return {
        "m1": m1,
        "k1": k1,
        "c1": c1,
        "body_frequency_hz": np.sqrt(k1 / m1) / (2 * np.pi),
        "damping_ratio": c1 / (2 * np.sqrt(k1 * m1)),
        **{f"{name}_sd_pct": sd[:, j] for j, name in enumerate(SD_NAMES)},
        "at_bound": np.any(fit.bound != 0, axis=1),
        "bound": _describe(fit.bound, lambda n, side: f"{n} {'low' if side < 0 else 'high'}"),
        "fallback": _describe(fit.held, lambda n, held: n),
        "held": fit.held @ np.array([1, 2, 4]),
        "held_at": np.where(
            fit.held.any(axis=1), np.where(fit.held_at_bound.any(axis=1), "bound", "nominal"), ""
        ).astype(object),
        "m1_source": source,
        "likelihood_weight": fit.m1_weight,
        "m1_conflict": fit.m1_conflict,
        "m1_information_ratio": fit.m1_ratio,
        "c2": np.full(b, idn.c2),
        "damper_ratio": ratio,
        "gd_n0": np.exp(beta[:, 0]),
        "waviness": beta[:, 1],
        "curvature": beta[:, 2],
        "prior": codes,
        "events": found,
        **{f"weight_{kd}": fit.weights[:, j] for j, kd in enumerate(model.PRIOR_KINDS)},
        "neg_log_likelihood": fit.value,
        "converged": fit.converged,
        "implausible": implausible,
        "flag": ~fit.converged
        | implausible
        | dead
        | ~np.all(np.isfinite(theta), axis=1)
        | ~np.isfinite(ratio),
    }


@register("adaptive", sensors=("a1",), optional=("a2", "deflection"))
def adaptive(
    observed,
    dt,
    speed,
    car,
    truth=None,
    *,
    batch: int = 50,
    iters: int = 6,
    prior: str = "auto",
    warp: bool = False,
    events: bool = True,
    asymmetry: bool = True,
    m1_known: bool = False,
    car_prior: Mapping | None = None,
    ranges: Mapping | None = None,
    fallback: str = FALLBACK,
):
    """Identify the vehicle (m1, k1, c1), the road's spectrum and the damper's asymmetry from
    the data, then rebuild the road.

    Parameters
    ----------
    observed : dict
        ``"a1"`` (m/s^2) required; ``"a2"`` (m/s^2) and ``"deflection"`` (m) used when
        present; each ``(samples, n)``.
    dt : float
        Time step, s.
    speed : float
        Speed, m/s.
    car : QuarterCar
        Nominal car: the starting point, and the source of ``m2``, ``k2`` and ``c2``.
    truth : None
        Never used (blind estimator).
    batch : int
        Samples processed together (memory against vectorisation), >= 1.
    iters : int
        Fisher-scoring iterations of each polish, >= 1.
    prior : {"auto", "iso", "slope", "convex"}
        Road prior: ISO 8608 with ``w = 2``, a free waviness ``w``, or ``w`` and a convex
        curvature; ``"auto"`` keeps per sample the one with the best Bayesian information
        criterion.
    warp : bool
        Bilinear-warped transfer functions: exact for a recording simulated by constant-step
        Newmark at ``dt``; a real recorder samples a continuous response (False).
    events : bool
        Leave discrete events (potholes, humps) out of the identification.
    asymmetry : bool
        Identify and remove an asymmetric damper's internal force (needs the deflection).
    m1_known : bool
        The nominal car's sprung mass is the true one (a weighed vehicle): m1 is not
        identified (it is the one parameter that only the road prior can give), k1/m1,
        c1/m1 and the road prior still are.
    car_prior : mapping, optional
        What the user knows of the car: ``{"m1": 0.15, "k1": 0.3, "c1": 0.3}``, each the
        relative uncertainty (one standard deviation, 0.15 = 15 %; ``inf`` for none) of the
        nominal car's value; a Gaussian prior on ``log m1``, ``log k1``, ``log c1`` (standard
        deviation ``ln(1 + u)``) centred on the nominal car is added to the likelihood.
        Keys left out keep :data:`DEFAULT_CAR_PRIOR` (1.0: a factor 2). A car file's
        ``*_uncertainty_pct`` keys give it through :func:`prior_from_car_fields`. A finite
        ``"m1"`` is a stated mass (with a2 or the deflection recorded): m1 is held at the
        nominal car's value unless the recording knows it better than the statement, its
        likelihood tempered by how far the road departs from its spectral model, and
        contradicts it (``info["m1_source"]``; docs/adaptive.md, "A stated mass").
    ranges : mapping, optional
        Overrides of :data:`roadest.vehicle.PHYSICAL_RANGES` (keys ``m1_over_nominal``,
        ``body_frequency_hz``, ``damping_ratio``; ``(low, high)``). The search never leaves
        them, and a search that ends on one of their bounds is not taken for a car: that
        coordinate (m1, the body frequency or the damping ratio) is held (``fallback``) and
        the rest identified again, until none is on a bound; with a1 alone all three are
        held at the nominal car's values at once. ``info`` says where.
    fallback : {"bound", "nominal"}
        Where such a coordinate is held with the wheel's sensors: on the bound the search
        ended on (:data:`FALLBACK`, measured the better on the study's realism conditions,
        docs/adaptive.md) or at the nominal car's value.

    Returns
    -------
    road : ndarray
        ``(samples, n)``, m.
    info : dict
        Per sample: identified ``m1`` (kg), ``k1`` (N/m), ``c1`` (N s/m, mean of compression
        and rebound), ``c2`` (N s/m, the nominal car's), ``damper_ratio`` (rebound over
        compression, 1 where no asymmetry is significant), ``gd_n0`` (m^3), ``waviness``,
        ``curvature``, ``prior`` (0 iso, 1 slope, 2 convex), ``events`` (discrete events left
        out), ``neg_log_likelihood``, ``converged``, ``implausible`` (a parameter off
        nominal by more than a factor 3) and ``flag`` (not converged, implausible, or a
        sensor that recorded a constant); the car's ``body_frequency_hz`` (Hz) and
        ``damping_ratio``; ``at_bound`` (bool: the search ended on a physical bound),
        ``bound`` (str, e.g. ``"m1 high"``; "" if none), ``fallback`` (str: the coordinates
        held, e.g. ``"m1"`` or ``"m1, body_frequency, damping_ratio"``; "" if none), ``held`` (the same as bits: 1
        m1, 2 body frequency, 4 damping ratio) and ``held_at`` (``"bound"``, ``"nominal"``
        or ""); ``m1_source`` (``"identified"``, ``"stated"``: held at a stated mass,
        ``"known"``: ``m1_known``, ``"bound"`` or ``"nominal"``: held by the fallback),
        ``likelihood_weight`` (the likelihood's weight in m1 for the road's misfit, 1
        without a stated mass), ``m1_conflict`` (the recording's m1 against the stated one,
        in standard deviations of their difference) and ``m1_information_ratio`` (the
        tempered likelihood's information in log m1 over the statement's). The reported
        m1, k1, c1 are the car the road was rebuilt with (after any fallback).
    """
    if truth is not None:
        raise ValueError("adaptive is blind: truth must be None")
    if int(batch) != batch or batch < 1:
        raise ValueError(f"batch must be an integer >= 1, got {batch!r}")
    if int(iters) != iters or iters < 1:
        raise ValueError(f"iters must be an integer >= 1, got {iters!r}")
    if prior not in PRIORS:
        raise ValueError(f"prior must be one of {PRIORS}, got {prior!r}")
    if fallback not in FALLBACKS:
        raise ValueError(f"fallback must be one of {FALLBACKS}, got {fallback!r}")
    bounds = physical_bounds(car, ranges)
    cprior = _car_prior(car, car_prior)
    stated = car_prior is not None and "m1" in car_prior and math.isfinite(car_prior["m1"])
    n_samples = observed["a1"].shape[0]
    roads, infos = [], []
    for start in range(0, n_samples, int(batch)):
        part = {s: x[start : start + int(batch)] for s, x in observed.items()}
        r, i = _batch(
            part,
            dt,
            speed,
            car,
            int(iters),
            prior,
            bool(warp),
            bool(events),
            bool(asymmetry),
            bool(m1_known),
            bounds,
            cprior,
            stated,
            fallback,
        )
        roads.append(r)
        infos.append(i)
    info = {k: np.concatenate([i[k] for i in infos]) for k in infos[0]}
    return np.concatenate(roads), info
