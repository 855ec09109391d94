"""The network table: per section and direction of travel, the passes and drives, the IRI (mean
over passes), the spread between passes, a confidence interval, the ISO 8608 class, the
coverage and every flag with its reason (docs/survey.md, "The network table")."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import iso8608

PASS_REL_SD = 0.08
"""Prior per-pass error model: the standard deviation of one pass's IRI, a fraction of the
IRI (8 % is the sd that gives the 9.2 % mean absolute difference measured between two
same-direction drives of one street, ``E|X - Y| = 2 sd / sqrt(pi)``); the survey's own
scatter between passes updates it (:func:`pass_floor`)."""
PRIOR_DF = 2.0
"""Degrees of freedom :data:`PASS_REL_SD` weighs in :func:`pass_floor`, and the floor weighs
in each record's interval (:func:`interval`)."""
LEVEL = 0.95
"""Confidence level of the interval."""
MIN_PASS_COVERAGE = 0.5
"""A pass covering less of the section than this enters no figure (it is counted and flagged)."""
FULL_COVERAGE = 0.9
"""Coverage below which a record is flagged."""
DIRECTIONS = (1, -1)


def passes_of(matches: pd.DataFrame, lengths: dict) -> pd.DataFrame:
    """Group one drive's match rows into passes: rows of one section and direction that follow
    each other within a section's length of drive distance are one pass.

    Returns
    -------
    pandas.DataFrame
        ``id``, ``direction``, ``coverage`` (summed, at most 1), ``iri_m_per_km`` (the rows'
        length-weighted mean), ``gd_n0``, ``start_m``.
    """
    out = []
    for (sid, d), g in matches.sort_values("start_m").groupby(["id", "direction"], sort=False):
        gap = g["start_m"].to_numpy()[1:] - g["end_m"].to_numpy()[:-1]
        pass_no = np.concatenate([[0], np.cumsum(gap > lengths[sid])])
        for _, p in g.groupby(pass_no):
            w = (p["end_m"] - p["start_m"]).to_numpy()
            ok = p["iri_m_per_km"].notna().to_numpy()
            gd_ok = p["gd_n0"].notna().to_numpy()
            out.append(
                {
                    "id": sid,
                    "direction": int(d),
                    "start_m": float(p["start_m"].iloc[0]),
                    "coverage": float(min(1.0, p["coverage"].sum())),
                    "iri_m_per_km": float(np.average(p["iri_m_per_km"][ok], weights=w[ok]))
                    if ok.any()
                    else math.nan,
                    "gd_n0": float(np.average(p["gd_n0"][gd_ok], weights=w[gd_ok]))
                    if gd_ok.any()
                    else math.nan,
                }
            )
    return pd.DataFrame(
        out, columns=["id", "direction", "start_m", "coverage", "iri_m_per_km", "gd_n0"]
    )


def pass_floor(groups, prior: float = PASS_REL_SD, prior_df: float = PRIOR_DF):
    """The per-pass error model of a survey, from its own passes: the relative sd between
    passes pooled over every record with two passes or more, with ``prior`` worth
    ``prior_df`` degrees of freedom, ``r^2 = (nu0 prior^2 + sum (n_i - 1) (s_i / m_i)^2) /
    (nu0 + sum (n_i - 1))``.

    Parameters
    ----------
    groups : iterable of array_like
        Each record's passes' IRIs, m/km.

    Returns
    -------
    (float, float)
        The relative sd and its degrees of freedom.
    """
    num, df = prior_df * prior**2, prior_df
    for v in groups:
        v = np.asarray(v, dtype=float)
        m = float(np.mean(v)) if v.size else 0.0
        if v.size >= 2 and m > 0:
            num += (v.size - 1) * float(np.var(v, ddof=1)) / m**2
            df += v.size - 1
    return math.sqrt(num / df), df


def interval(
    values: np.ndarray, level: float = LEVEL, rel_sd: float = PASS_REL_SD
) -> tuple[float, float, float]:
    """Mean and confidence interval of a section's IRI from its passes' IRIs (m/km).

    A t-interval over the passes whose variance pools the passes' sample variance (``n - 1``
    degrees of freedom) with the per-pass error model ``(rel_sd * mean)^2`` (the survey's,
    :func:`pass_floor`) worth :data:`PRIOR_DF` degrees of freedom:
    ``s^2 = ((n - 1) s_p^2 + nu0 sd0^2) / (n - 1 + nu0)``, ``mean +- t(level, n - 1 + nu0)
    s / sqrt(n)``. One pass rests on the model alone. Assumes the passes independent and
    unbiased (a calibrated car) with normal errors: an error all passes of a section share
    (a calibration's residual, the estimator's own bias) is not in it.
    """
    from scipy import stats

    v = np.asarray(values, dtype=float)
    n = v.size
    m = float(np.mean(v))
    sd0 = rel_sd * abs(m)
    ss = float(np.sum((v - m) ** 2)) if n > 1 else 0.0
    df = n - 1 + PRIOR_DF
    s = math.sqrt((ss + PRIOR_DF * sd0**2) / df)
    half = float(stats.t.ppf(0.5 + level / 2, df)) * s / math.sqrt(n)
    return m, m - half, m + half


def _union(spans) -> float:
    total, cur = 0.0, None
    for a, b in sorted(spans):
        if cur is None or a > cur[1]:
            total += 0.0 if cur is None else cur[1] - cur[0]
            cur = [a, b]
        else:
            cur[1] = max(cur[1], b)
    return total + (0.0 if cur is None else cur[1] - cur[0])


def network_table(
    network, matches: dict, drives: dict, min_pass_coverage: float = MIN_PASS_COVERAGE
) -> pd.DataFrame:
    """The network table from every drive's matches.

    Parameters
    ----------
    network : geopandas.GeoDataFrame
        The sections (``id``, LineStrings in WGS84).
    matches : dict
        Drive id -> its match rows (:func:`roadest.survey.match.match_passes`).
    drives : dict
        Drive id -> ``{"car": str, "calibrated": bool}``.
    min_pass_coverage : float
        A pass covering less of its section than this enters no figure (counted, flagged).

    Returns
    -------
    pandas.DataFrame
        Per section and direction (+1 then -1): ``id``, ``direction``, ``length_m``,
        ``passes``, ``drives`` (count), ``drive_ids``, ``cars``, ``calibrated`` (every pass
        from a calibrated car), ``iri_m_per_km``, ``spread_m_per_km`` (sd between passes),
        ``spread_pct``, ``ci_low``, ``ci_high`` (m/km, :func:`interval`), ``gd_n0``,
        ``iso_class``, ``coverage`` (union of the passes' chainage over the length),
        ``flag``, ``flag_reason``; ``attrs["pass_rel_sd"]`` and ``attrs["pass_rel_sd_df"]``:
        the survey's per-pass error model the intervals use (:func:`pass_floor`).
    """
    from .. import geo

    lengths = {
        sid: float(np.sum(geo.wgs84_distance(*_ends(g))))
        for sid, g in zip(network["id"], network.geometry)
    }
    all_passes, spans = [], {}
    for did, m in matches.items():
        if m.empty:
            continue
        p = passes_of(m, lengths)
        p["drive"] = did
        all_passes.append(p)
        for r in m.itertuples():
            a, b = sorted((r.chainage_from_m, r.chainage_to_m))
            spans.setdefault((r.id, int(r.direction)), []).append((a, b))
    cols = ["id", "direction", "start_m", "coverage", "iri_m_per_km", "gd_n0", "drive"]
    passes = pd.concat(all_passes, ignore_index=True) if all_passes else pd.DataFrame(columns=cols)
    rows = []
    groups = dict(tuple(passes.groupby(["id", "direction"])))
    empty = passes.iloc[:0]
    floor, floor_df = pass_floor(
        _used(p, min_pass_coverage)["iri_m_per_km"].to_numpy() for p in groups.values()
    )
    for sid in network["id"]:
        for d in DIRECTIONS:
            p = groups.get((sid, d), empty)
            span = spans.get((sid, d), [])
            rows.append(_record(sid, d, lengths[sid], p, span, drives, min_pass_coverage, floor))
    table = pd.DataFrame.from_records(rows)
    table.attrs.update(pass_rel_sd=floor, pass_rel_sd_df=floor_df)
    return table


def _used(p: pd.DataFrame, min_cov: float) -> pd.DataFrame:
    return p[(p["coverage"] >= min_cov) & p["iri_m_per_km"].notna()]


def _ends(line):
    xy = np.asarray(line.coords, dtype=float)
    return xy[:-1, 1], xy[:-1, 0], xy[1:, 1], xy[1:, 0]


def _record(sid, d, length, p, spans, drives, min_cov, floor) -> dict:
    used = _used(p, min_cov)
    short = len(p) - len(used)
    coverage = min(1.0, _union(spans) / length) if spans else 0.0
    ids = sorted(set(used["drive"]))
    rec = {
        "id": sid, "direction": d, "length_m": round(length, 3), "passes": len(used),
        "drives": len(ids), "drive_ids": ",".join(ids),
        "cars": ",".join(sorted({drives[i]["car"] for i in ids})),
        "calibrated": bool(ids) and all(drives[i]["calibrated"] for i in ids),
        "iri_m_per_km": None, "spread_m_per_km": None, "spread_pct": None, "ci_low": None,
        "ci_high": None, "gd_n0": None, "iso_class": None, "coverage": round(coverage, 4),
    }  # fmt: skip
    reasons = []
    if len(used):
        v = used["iri_m_per_km"].to_numpy()
        mean, lo, hi = interval(v, rel_sd=floor)
        rec.update(iri_m_per_km=mean, ci_low=lo, ci_high=hi)
        if v.size > 1:
            sd = float(np.std(v, ddof=1))
            rec.update(spread_m_per_km=sd, spread_pct=100.0 * sd / mean)
            if sd > 2 * floor * mean:
                reasons.append(
                    f"passes spread {100 * sd / mean:.0f} % (over twice the error model)"
                )
        else:
            reasons.append("one pass: the interval is the per-pass error model's")
        gd = used["gd_n0"].dropna()
        if len(gd):
            rec["gd_n0"] = float(gd.mean())
            rec["iso_class"] = iso8608.classify(rec["gd_n0"])
        if not rec["calibrated"]:
            reasons.append("uncalibrated car: the IRI and interval carry its unknown bias")
    elif len(p):
        reasons.append(f"no pass covering {min_cov:.0%} of the section with an IRI")
    else:
        reasons.append("not driven in this direction")
    if short and len(used):
        reasons.append(f"{short} pass(es) covering under {min_cov:.0%} left out")
    if len(p) and coverage < FULL_COVERAGE:
        reasons.append(f"covered {100 * coverage:.0f} % of the section")
    rec["flag"] = bool(reasons)
    rec["flag_reason"] = "; ".join(reasons) if reasons else None
    return rec


def direction_spreads(table: pd.DataFrame) -> dict:
    """Same-direction and opposite-direction spread over the network table (m/km, %).

    Returns
    -------
    dict
        ``same_direction_sd_pct``: mean over records with two passes or more of the sd
        between their passes in % of their mean (None without such a record);
        ``same_direction_records``: how many; ``opposite_mad_pct``: mean over sections with an
        IRI in both directions of ``|IRI(+1) - IRI(-1)|`` in % of their mean;
        ``opposite_sections``: how many.
    """
    multi = table[table["passes"] >= 2]
    same = None if multi.empty else float(multi["spread_pct"].mean())
    wide = table.pivot_table(index="id", columns="direction", values="iri_m_per_km")
    both = wide.dropna() if set(DIRECTIONS) <= set(wide.columns) else wide.iloc[:0]
    opp = None
    if len(both):
        a, b = both[1].to_numpy(), both[-1].to_numpy()
        opp = float(np.mean(100.0 * np.abs(a - b) / ((a + b) / 2)))
    return {
        "same_direction_sd_pct": same,
        "same_direction_records": int(len(multi)),
        "opposite_mad_pct": opp,
        "opposite_sections": int(len(both)),
    }
