"""Calibrate a car with a phone on a reference IRI per section, driven at two or more speeds.

The half-car inverse (:func:`roadest.calibration.estimate_profile`) of a prior car, its IRI
corrected per block by ``g (v / v_ref) ** beta`` (model ``"speed"``), or the prior's own
parameters fitted within their bounds (``"halfcar"``), or both: a MAP fit of the log ratio
of estimated to reference IRI per section against the prior's spread. docs/real-car.md
("Calibration from section IRIs") has the reasoning and the measurements.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.optimize

from .. import halfcar, iri
from ..halfcar import HalfCar
from .fit import BAND_HZ, Calibration, Drive, _phone_ahead_of_mid, bounds, estimate_profile

MODELS = ("speed", "halfcar", "both")
"""What :func:`calibrate_iri` fits: the speed-dependent gain, the half-car, or both."""
CAR_PARAMETERS = (
    "k_front",
    "c_front",
    "k_rear",
    "c_rear",
    "i_pitch",
    "a",
    "phone_ahead_of_mid",
    "holder_hz",
    "holder_zeta",
)
"""The half-car's parameters the ``"halfcar"`` model may fit (the holder's only with one)."""
PRIOR_SD = {
    "gain": 0.5,
    "speed_exponent": 1.0,
    "k_front": 0.5,
    "c_front": 0.5,
    "k_rear": 0.5,
    "c_rear": 0.5,
    "i_pitch": 0.4,
    "a": 0.1,
    "phone_ahead_of_mid": 0.5,
    "holder_hz": 0.4,
    "holder_zeta": 0.7,
}
"""The prior's spread of each parameter: of its natural log, except ``a`` (in wheelbases),
``phone_ahead_of_mid`` (m) and ``speed_exponent`` (itself)."""
LINEAR = ("a", "phone_ahead_of_mid", "speed_exponent")
"""Parameters fitted on a linear scale (the others on a log scale)."""
LIMITS = {"gain": (0.25, 4.0), "speed_exponent": (-3.0, 3.0)}
"""Bounds of the IRI gain and of the speed exponent."""
SECTION_SD = 0.05
"""Spread of ``log(estimated / reference IRI)`` per section the fit assumes (the reference
profiler's error and the estimate's own scatter, a few per cent each); the uncertainty
reported uses the larger of it and the residuals' own."""
DETERMINED = 0.5
"""A parameter is determined by the IRIs when they shrink its prior spread below this
fraction; an undetermined one is held at its prior."""
REFUSE_PCT = 10.0
"""Mean absolute error of the held-out sections' IRI (%) above which the calibration is
refused."""
MARGIN_M = 20.0
"""Sections within this distance of the start or end of an inverted run are left out, m."""
TRUSTED_SPEEDS = (0.8, 1.1)
"""The survey speeds the calibration holds at, as fractions of the slowest and the fastest
calibration drive's (measured, docs/real-car.md)."""
DX_M = 0.05
"""Grid of the estimated profile the IRI is computed on, m."""


@dataclasses.dataclass(frozen=True)
class Parameter:
    """What the fit says of one parameter.

    Attributes
    ----------
    name : str
        A :data:`CAR_PARAMETERS` name, ``"gain"`` or ``"speed_exponent"``.
    value : float
        Its value in the calibration (SI units; ``phone_ahead_of_mid`` in m).
    prior : float
        The prior's value.
    sd : float
        Posterior standard deviation on the fit's scale (of the log for a log-scaled
        parameter, i.e. about the relative uncertainty), NaN for a held one.
    prior_sd : float
        The prior's on the same scale.
    status : str
        ``"fitted"``, ``"on bound"`` (fitted, ended on a bound), ``"held (given)"`` (given by
        the user) or ``"held at prior (undetermined)"``.
    """

    name: str
    value: float
    prior: float
    sd: float
    prior_sd: float
    status: str

    def as_dict(self) -> dict:
        """Plain Python types."""
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class IriCalibration:
    """A calibration fitted on section IRIs, and what the fit determined.

    Attributes
    ----------
    calibration : Calibration
        For :func:`estimate_profile` and ``roadest survey`` (``source="section_iri"``).
    parameters : tuple of Parameter
        Every parameter of the model, fitted or held.
    sections : int
        Sections (passes) fitted.
    residual_pct : float
        Mean absolute IRI error of the fitted sections after the fit, %.
    held_out_pct : float
        Mean absolute IRI error of each half of the sections predicted by a fit on the other
        half (alternate sections of each drive), %.
    speed_out_pct : dict
        With three or more speeds: per interior speed (m/s), the mean absolute IRI error of
        its sections predicted by a fit on the other speeds, %.
    refused : str
        Why the calibration predicts badly ("" when it does not).
    """

    calibration: Calibration
    parameters: tuple
    sections: int
    residual_pct: float
    held_out_pct: float
    speed_out_pct: dict
    refused: str = ""

    def as_dict(self) -> dict:
        """Plain Python types (JSON-safe)."""
        return {
            "parameters": [p.as_dict() for p in self.parameters],
            "sections": self.sections,
            "residual_pct": self.residual_pct,
            "held_out_pct": self.held_out_pct,
            "speed_out_pct": {str(k): v for k, v in self.speed_out_pct.items()},
            "refused": self.refused,
        }


def section_iris(x: np.ndarray, road: np.ndarray, sections) -> np.ndarray:
    """IRI (m/km) per section ``(start_m, end_m)`` of a profile on ``x = j dx`` that may hold
    NaN (stops): the golden car run over each finite run; NaN for a section not inside one
    run with :data:`MARGIN_M` to spare at each end."""
    dx = float(x[1] - x[0])
    ok = np.isfinite(road)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
    out = np.full(len(sections), np.nan)
    for i0, i1 in zip(edges[::2], edges[1::2]):
        lo, hi = x[i0] + MARGIN_M, x[i1 - 1] - MARGIN_M
        if hi - lo < 1.0:
            continue
        rs = iri.rectified_slope(road[i0:i1], dx)
        xs = x[i0 : i0 + rs.size]
        for k, (start, end) in enumerate(sections):
            if start >= lo and end <= min(hi, xs[-1]):
                sel = (xs >= start) & (xs < end)
                if np.any(sel):
                    out[k] = 1000.0 * rs[sel].mean()
    return out


def _free_names(model: str, nominal: HalfCar, held) -> list[str]:
    names = ["gain"]
    if model in ("speed", "both"):
        names.append("speed_exponent")
    if model in ("halfcar", "both"):
        for n in CAR_PARAMETERS:
            if n.startswith("holder") and nominal.holder_hz is None:
                continue
            if n in held or (n == "phone_ahead_of_mid" and "x_phone" in held):
                continue
            if n == "a" and "b" in held:
                continue
            names.append(n)
    return names


def _prior_value(name: str, nominal: HalfCar) -> float:
    if name == "gain":
        return 1.0
    if name == "speed_exponent":
        return 0.0
    if name == "phone_ahead_of_mid":
        return _phone_ahead_of_mid(nominal)
    return float(getattr(nominal, name))


def _spread(name: str, nominal: HalfCar) -> float:
    return PRIOR_SD[name] * (nominal.wheelbase if name == "a" else 1.0)


def _limits(name: str, nominal: HalfCar) -> tuple[float, float]:
    return LIMITS[name] if name in LIMITS else bounds(nominal)[name]


class _Problem:
    """The parameters on the fit's whitened scale ``z`` (prior: 0 with unit spread)."""

    def __init__(self, names, nominal: HalfCar, fixed: dict, v_ref: float):
        self.names, self.nominal, self.fixed, self.v_ref = list(names), nominal, fixed, v_ref
        self.prior = np.array([_prior_value(n, nominal) for n in names])
        self.sd = np.array([_spread(n, nominal) for n in names])
        self.log = np.array([n not in LINEAR for n in names])
        lims = np.array([_limits(n, nominal) for n in names]).reshape(-1, 2)
        self.lo, self.hi = self.to_z(lims[:, 0]), self.to_z(lims[:, 1])

    def to_z(self, v):
        v = np.asarray(v, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(self.log, np.log(np.maximum(v, 1e-300) / self.prior), v - self.prior)
        return t / self.sd

    def values(self, z) -> dict:
        t = z * self.sd
        v = np.where(self.log, self.prior * np.exp(t), self.prior + t)
        return {**self.fixed, **dict(zip(self.names, v))}

    def calibration(self, z, speeds) -> Calibration:
        return to_calibration(self.values(z), self.nominal, self.v_ref, speeds)


def to_calibration(values: dict, nominal: HalfCar, v_ref: float, speeds) -> Calibration:
    """The :class:`Calibration` of parameter ``values`` (names as :class:`Parameter`'s;
    missing ones at the prior) on the prior car ``nominal``."""
    fields = {n: v for n, v in values.items() if n in CAR_PARAMETERS}
    if "a" in fields:
        fields["b"] = nominal.wheelbase - fields["a"]
    if "phone_ahead_of_mid" in fields:
        a, b = fields.get("a", nominal.a), fields.get("b", nominal.b)
        fields["x_phone"] = fields.pop("phone_ahead_of_mid") + 0.5 * (a - b)
    return Calibration(
        car=nominal.replace(**fields),
        gain=1.0,
        offsets_m=(),
        speeds=tuple(float(v) for v in speeds),
        r2=(),
        band_hz=BAND_HZ,
        trusted_hz=(),
        iri_gain=float(values.get("gain", 1.0)),
        iri_speed_exponent=float(values.get("speed_exponent", 0.0)),
        iri_speed_ref_m_s=float(v_ref),
        source="section_iri",
    )


def _predict(c: Calibration, drives, sections) -> np.ndarray:
    """Estimated IRI of every section of every drive (m/km), concatenated."""
    out = []
    for d, s in zip(drives, sections):
        x, road = estimate_profile(c, d.accel, d.dt, distance=d.distance, dx=DX_M)
        out.append(section_iris(x, road, s[:, :2]))
    return np.concatenate(out)


def _solve(problem: _Problem, drives, sections, ref, weight, z0, speeds):
    """The MAP fit over the sections with ``weight`` 1 (0: left out): ``(z, jacobian)``."""
    use = weight > 0

    def residual(z):
        est = _predict(problem.calibration(z, speeds), drives, sections)
        return np.concatenate([(np.log(est[use]) - np.log(ref[use])) / SECTION_SD, z])

    sol = scipy.optimize.least_squares(
        residual, np.clip(z0, problem.lo, problem.hi), bounds=(problem.lo, problem.hi),
        method="trf", x_scale=1.0, diff_step=1e-3, xtol=1e-6, ftol=1e-8,
    )  # fmt: skip
    return sol.x, sol.jac[: int(use.sum())]


def calibrate_iri(
    drives: list[Drive],
    sections: list,
    nominal: HalfCar = halfcar.SEDAN,
    *,
    model: str = "speed",
    held: tuple = (),
) -> IriCalibration:
    """Fit a calibration to drives over sections of known IRI (module docstring).

    Parameters
    ----------
    drives : list of Drive
        The recordings (:func:`roadest.calibration.drive`), at two or more speeds for the
        speed-dependent gain (at one speed its exponent is undetermined and held at 0).
    sections : list of array_like
        Per drive, rows ``(start_m, end_m, iri_m_per_km)``: the sections it drove, in m of
        the drive's distance from its first sample, and their reference IRI.
    nominal : HalfCar
        The prior car (e.g. :data:`roadest.halfcar.SEDAN` with the measured wheelbase).
    model : str
        One of :data:`MODELS`.
    held : tuple of str
        HalfCar fields the user gave (held as given, never fitted).

    Returns
    -------
    IriCalibration
        Its ``refused`` says why when the held-out sections are predicted worse than
        :data:`REFUSE_PCT` in the mean.
    """
    if model not in MODELS:
        raise ValueError(f"model must be one of {', '.join(MODELS)}, got {model!r}")
    if not drives or not all(isinstance(d, Drive) for d in drives):
        raise ValueError("drives must be a non-empty list of calibration.Drive (see drive())")
    if len(sections) != len(drives):
        raise ValueError(
            f"sections must have one table per drive ({len(drives)}), got {len(sections)}"
        )
    unknown = sorted(set(held) - set(halfcar.UNITS))
    if unknown:
        raise ValueError(f"held: unknown HalfCar field(s) {', '.join(unknown)}")
    tables = []
    for i, s in enumerate(sections):
        s = np.asarray(s, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(s)) or np.any(s[:, 1] <= s[:, 0]) or np.any(s[:, 2] <= 0):
            raise ValueError(
                f"sections of drive {i}: rows need start_m < end_m and iri_m_per_km > 0 "
                "(finite numbers)"
            )
        tables.append(s)
    speeds = [d.speed for d in drives]
    v_ref = float(math.sqrt(min(speeds) * max(speeds)))
    names = _free_names(model, nominal, held)
    # the sections the inverse covers (the stops and run ends do not move with the car)
    first = _predict(to_calibration({}, nominal, v_ref, speeds), drives, tables)
    keep = np.isfinite(first) & (first > 0)
    parts = np.cumsum([0] + [t.shape[0] for t in tables])
    tables = [t[keep[a:b]] for t, a, b in zip(tables, parts[:-1], parts[1:])]
    if sum(t.shape[0] for t in tables) < len(names):
        raise ValueError(
            f"{int(keep.sum())} section(s) lie inside the inverted runs ({MARGIN_M:g} m from "
            f"each end of each); {len(names)} parameters need at least as many"
        )
    ref = np.concatenate([t[:, 2] for t in tables])
    drive_of = np.concatenate([np.full(t.shape[0], i) for i, t in enumerate(tables)])
    ones = np.ones(ref.size)

    problem = _Problem(names, nominal, {}, v_ref)
    z, jac = _solve(problem, drives, tables, ref, ones, np.zeros(len(names)), speeds)
    sd, shrink = _posterior(problem, drives, tables, ref, z, jac, speeds)
    undetermined = [n for n, r in zip(names, shrink) if r >= DETERMINED]
    if undetermined:
        fit_names = [n for n in names if n not in undetermined]
        problem = _Problem(fit_names, nominal, {}, v_ref)
        z0 = np.array([zz for n, zz in zip(names, z) if n not in undetermined])
        z, jac = _solve(problem, drives, tables, ref, ones, z0, speeds)
        sd, _ = _posterior(problem, drives, tables, ref, z, jac, speeds)
    c = problem.calibration(z, speeds)
    est = _predict(c, drives, tables)
    residual = float(100 * np.mean(np.abs(est / ref - 1)))

    # held out: alternate sections of each drive, each half predicted from the other
    rank = np.concatenate([np.arange(t.shape[0]) for t in tables])
    errs = []
    for half in (0, 1):
        w = (rank % 2 != half).astype(float)
        if w.sum() >= len(problem.names) and (w == 0).any():
            zh, _ = _solve(problem, drives, tables, ref, w, z, speeds)
            e = _predict(problem.calibration(zh, speeds), drives, tables)[w == 0]
            errs.append(np.abs(e / ref[w == 0] - 1))
    held_out = float(100 * np.mean(np.concatenate(errs))) if errs else math.nan

    # with three speeds or more: each interior speed predicted from the others
    speed_out = {}
    order = np.argsort(speeds)
    for i in order[1:-1] if len(set(np.round(speeds, 1))) >= 3 else ():
        w = (drive_of != i).astype(float)
        zh, _ = _solve(problem, drives, tables, ref, w, z, speeds)
        e = _predict(problem.calibration(zh, speeds), drives, tables)[w == 0]
        speed_out[round(float(speeds[i]), 2)] = float(100 * np.mean(np.abs(e / ref[w == 0] - 1)))

    refused = ""
    worst = max([held_out] + list(speed_out.values()))
    if math.isfinite(worst) and worst > REFUSE_PCT:
        refused = (
            f"the sections held out are predicted {worst:.1f} % off in the mean (more than "
            f"{REFUSE_PCT:g} %): the IRIs do not fit one car (check the sections' positions and "
            "that the reference IRI is of the lane driven)"
        )
    params = _report(problem, names, undetermined, held, nominal, z, sd)
    return IriCalibration(c, params, int(ref.size), residual, held_out, speed_out, refused)


def _posterior(problem, drives, tables, ref, z, jac, speeds):
    """Posterior standard deviations on the fit's scale, and their ratio to the prior's."""
    est = _predict(problem.calibration(z, speeds), drives, tables)
    r = np.log(est) - np.log(ref)
    inflate = max(1.0, float(np.sqrt(np.mean(r**2))) / SECTION_SD)
    info = (jac.T @ jac) / inflate**2 + np.eye(len(problem.names))
    shrink = np.sqrt(np.diag(np.linalg.inv(info)))
    return shrink * problem.sd, shrink


def _report(problem, names, undetermined, held, nominal, z, sd) -> tuple:
    values = problem.values(z)
    edge = np.minimum(z - problem.lo, problem.hi - z) < 1e-3 * (problem.hi - problem.lo)
    fitted = dict(zip(problem.names, zip(sd, edge)))
    out = []
    for n in names:
        prior = _prior_value(n, nominal)
        if n in fitted:
            s, e = fitted[n]
            status = "on bound" if e else "fitted"
            out.append(Parameter(n, float(values[n]), prior, float(s), _spread(n, nominal), status))
        else:
            out.append(Parameter(n, prior, prior, math.nan, _spread(n, nominal),
                                 "held at prior (undetermined)"))  # fmt: skip
    for n in sorted(held):
        v = float(getattr(nominal, n)) if getattr(nominal, n) is not None else math.nan
        out.append(Parameter(n, v, v, math.nan, math.nan, "held (given)"))
    return tuple(out)
