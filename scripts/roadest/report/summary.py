"""Selecting a study's cells from the errors table, and the statistics per cell.

A study of the config (``config["studies"][name]``) is a mapping of lists, ``{road_classes,
parameters, variations_pct, speeds_kmh, snr_db}`` and, for the realism study, ``conditions``
(names of realism conditions); its cells are the product of its lists, in config order. A
study without ``conditions`` is at the paper's own condition, ``["paper"]``, and an errors
table without a ``condition`` column holds only that condition.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

CELL_KEYS = ("road_class", "param", "var_pct", "speed_kmh", "snr_db")
"""Columns of the errors table that identify a cell (besides ``sensors`` and ``condition``)."""
STUDY_KEYS = {
    "road_class": "road_classes",
    "param": "parameters",
    "var_pct": "variations_pct",
    "speed_kmh": "speeds_kmh",
    "snr_db": "snr_db",
}
"""Cell key -> the list of a study's config that gives its values."""
STUDIES = ("uncertainty", "speed", "noise")
"""The paper's studies (Tables 3 to 8); every one must be in the config."""
REALISM = "realism"
"""The realism study (Table 9): optional, the one study that lists ``conditions``."""
CONDITION = "condition"
"""Column of the errors table (and key of a cell) naming the realism condition."""
PAPER_CONDITION = "paper"
"""The condition of the paper's own model; of every row when the column is absent."""
METRIC_LABELS = {
    "relative_error": ("band-limited relative L2 error", "%"),
    "rms_error": ("relative RMS error (full band, means removed)", "%"),
    "gd_error": ("signed relative error of the fitted Gd(n0)", "%"),
    "correlation": ("correlation of the band-limited profiles", ""),
}
"""Headline metric -> (description, unit)."""
REQUIRED_COLUMNS = CELL_KEYS + (
    "estimator",
    "oracle",
    "sample",
    "flag",
    "bounded",
    "iri_error",
    "class_hit",
)
"""Columns every errors table must have (besides the headline metric)."""


def check_errors(errors: pd.DataFrame, metric: str) -> None:
    if not isinstance(errors, pd.DataFrame):
        raise ValueError(f"errors must be a pandas DataFrame, got {type(errors).__name__}")
    if metric not in METRIC_LABELS:
        raise ValueError(
            f"headline_metric must be one of {', '.join(METRIC_LABELS)}, got {metric!r}"
        )
    missing = [c for c in REQUIRED_COLUMNS + (metric,) if c not in errors.columns]
    if missing:
        raise ValueError(
            f"errors lacks column(s) {', '.join(missing)} (see the errors table contract)"
        )
    if "sensors" in errors.columns and errors["sensors"].nunique() > 1:
        raise ValueError(
            f"errors holds several sensor sets {sorted(errors['sensors'].unique())}; select one before reporting"
        )
    keys = [*CELL_KEYS, "estimator", "sample"] + [
        c for c in ("sensors", CONDITION) if c in errors.columns
    ]
    dup = errors.duplicated(keys)
    if dup.any():
        first = errors.loc[dup, keys].iloc[0].to_dict()
        raise ValueError(
            f"errors holds {int(dup.sum())} duplicate (cell, estimator, sample) row(s), e.g. {first}"
        )
    per_est = errors.groupby("estimator", sort=False)["oracle"].nunique()
    if (per_est > 1).any():
        raise ValueError(
            f"estimator(s) {list(per_est.index[per_est > 1])} have rows with both oracle values"
        )


def conditions_of(errors: pd.DataFrame) -> pd.Series:
    """The realism condition of every row: its ``condition`` column, else ``"paper"``.

    Parameters
    ----------
    errors : pandas.DataFrame
        Rows of the errors table.

    Returns
    -------
    pandas.Series
        Strings, on the index of ``errors``.
    """
    if CONDITION in errors.columns:
        return errors[CONDITION].astype(str)
    return pd.Series(PAPER_CONDITION, index=errors.index, dtype=str)


def study_conditions(study: Mapping, name: str = "study") -> list[str]:
    """The realism conditions of a study: its ``conditions`` list, or ``["paper"]`` without one.

    Parameters
    ----------
    study : mapping
        One study of a checked config's ``studies`` (:func:`roadest.config.validate`).
    name : str
        The study's name (callers pass it; the config's checks already named it).

    Returns
    -------
    list of str
        Condition names in config order.
    """
    return [str(v) for v in study.get("conditions", [PAPER_CONDITION])]


def study_cells(study: Mapping, name: str = "study") -> pd.DataFrame:
    """The cells of a study: the product of its lists, in config order.

    Parameters
    ----------
    study : mapping
        One study of a checked config's ``studies`` (:func:`roadest.config.validate` checks
        its lists): ``{road_classes, parameters, variations_pct (percent), speeds_kmh (km/h),
        snr_db (dB, inf for clean)}`` and optionally ``conditions`` (realism conditions).
    name : str
        The study's name (callers pass it; the config's checks already named it).

    Returns
    -------
    pandas.DataFrame
        One row per cell with the columns :data:`CELL_KEYS` (floats for the numeric keys), and
        ``condition`` (the last, fastest-varying key) if the study lists ``conditions``; a
        study without that list is at condition ``"paper"`` only.
    """
    from ..study.design import to_float

    lists = [
        [str(v) for v in study[cfg]] if key in ("road_class", "param") else
        [to_float(v) for v in study[cfg]]
        for key, cfg in STUDY_KEYS.items()
    ]  # fmt: skip
    columns = list(CELL_KEYS)
    if "conditions" in study:
        lists.append(study_conditions(study))
        columns.append(CONDITION)
    return pd.DataFrame(list(itertools.product(*lists)), columns=columns)


def extra_estimators(studies: Mapping) -> set[str]:
    """The estimators some study adds on its own conditions (``extra_estimators``)."""
    return {e for s in studies.values() for e in (s.get("extra_estimators") or {})}


def select_study(
    errors: pd.DataFrame, study: Mapping, name: str = "study", others=()
) -> pd.DataFrame:
    """Rows of ``errors`` whose cell (and condition) is one of the study's, without the rows
    of ``others`` (estimators other studies add, ``extra_estimators``) unless this study adds
    them too; an estimator this study adds is expected on its listed conditions only.

    Rows of an errors table without a ``condition`` column are at condition ``"paper"``; the
    rows returned always carry a ``condition`` column.

    Raises ``ValueError`` if a (cell, condition, estimator) of the study has no rows: a table
    with a silently missing cell would look complete.
    """
    own = {e: set(c) for e, c in (study.get("extra_estimators") or {}).items()}
    errors = errors[~errors["estimator"].isin(set(others) - set(own))]
    cells = study_cells(study)
    if CONDITION not in cells.columns:
        cells = cells.assign(**{CONDITION: PAPER_CONDITION})
    keys = [*CELL_KEYS, CONDITION]
    keyed = errors.astype({k: float for k in ("var_pct", "speed_kmh", "snr_db")}).astype(
        {"road_class": str, "param": str}
    )
    keyed[CONDITION] = conditions_of(errors)
    out = keyed.merge(cells, on=keys, how="inner")
    estimators = list(pd.unique(errors["estimator"]))
    have = set(map(tuple, out[keys + ["estimator"]].drop_duplicates().itertuples(index=False)))
    lacking = [
        (*cell, e)
        for cell in cells[keys].itertuples(index=False)
        for e in estimators
        if (*cell, e) not in have and (e not in own or getattr(cell, CONDITION) in own[e])
    ]
    if lacking:
        raise ValueError(
            f"errors has no rows for {len(lacking)} (cell, estimator) pair(s) of study {name!r}, e.g. "
            f"{dict(zip((*keys, 'estimator'), lacking[0]))}"
        )
    return out


def summarize(
    errors: pd.DataFrame, metric: str = "relative_error", by: Sequence[str] | None = None
) -> pd.DataFrame:
    """Per-cell, per-estimator statistics of ``metric``.

    Parameters
    ----------
    errors : pandas.DataFrame
        Rows of the errors table.
    metric : str
        Column to summarise (percent, or unitless for ``correlation``).
    by : sequence of str, optional
        Cell keys to group by (with ``estimator`` and ``oracle``); default :data:`CELL_KEYS`,
        and ``condition`` if ``errors`` has that column.

    Returns
    -------
    pandas.DataFrame
        One row per group with ``n`` (samples), ``flagged`` (flag set or metric not finite;
        excluded from every statistic), ``bounded`` (clipped vehicle draws, over all samples),
        and over the non-flagged samples: ``min``, ``mean``, ``max``, ``p5``, ``median``,
        ``p95`` (linear-interpolation percentiles, as ``numpy.percentile``), ``iri_error``
        (mean ``|iri_error|``, percent) and ``class_hit`` (percent of samples with the true
        ISO 8608 class).
    """
    check_errors(errors, metric)
    if by is None:
        by = [*CELL_KEYS] + ([CONDITION] if CONDITION in errors.columns else [])
    keys = ["estimator", "oracle", *by]
    df = errors.copy()
    df["_excluded"] = df["flag"].astype(bool) | ~np.isfinite(df[metric].astype(float))
    df["_bounded"] = df["bounded"].astype(bool)
    counts = df.groupby(keys, sort=False, dropna=False).agg(
        n=("sample", "size"), flagged=("_excluded", "sum"), bounded=("_bounded", "sum")
    )
    used = df[~df["_excluded"]].assign(
        _abs_iri=lambda d: d["iri_error"].astype(float).abs(),
        _hit=lambda d: 100.0 * d["class_hit"].astype(float),
        _m=lambda d: d[metric].astype(float),
    )
    g = used.groupby(keys, sort=False, dropna=False)
    stats = g.agg(
        min=("_m", "min"),
        mean=("_m", "mean"),
        max=("_m", "max"),
        median=("_m", "median"),
        iri_error=("_abs_iri", "mean"),
        class_hit=("_hit", "mean"),
    )
    stats["p5"] = g["_m"].quantile(0.05)
    stats["p95"] = g["_m"].quantile(0.95)
    out = counts.join(stats, how="left")
    out[["n", "flagged", "bounded"]] = out[["n", "flagged", "bounded"]].astype("int64")
    return out.reset_index()


def cell_rows(errors: pd.DataFrame, cell: Mapping) -> pd.DataFrame:
    """Rows of ``errors`` at ``cell`` (key -> value; a ``condition`` key matches
    :func:`conditions_of`, so a table without that column is at ``"paper"``)."""
    mask = np.ones(len(errors), bool)
    for key, value in cell.items():
        col = conditions_of(errors) if key == CONDITION else errors[key]
        mask &= (
            (col.astype(str) == str(value)).to_numpy()
            if key in ("road_class", "param", "sensors", CONDITION)
            else (col.astype(float) == float(value)).to_numpy()
        )
    return errors[mask]


def default_convergence_cells(studies: Mapping) -> list[dict]:
    """One cell per study for the convergence figure: the last value of each of its lists.

    Only the paper's studies (:data:`STUDIES`) are used; a cell carries ``condition`` only if
    its study lists conditions.
    """
    cells = []
    for name in STUDIES:
        if name in studies:
            cell = study_cells(studies[name], name).iloc[-1].to_dict()
            if cell not in cells:
                cells.append(cell)
    return cells


def running_statistics(values: np.ndarray, q: tuple[float, float] = (0.05, 0.95)) -> pd.DataFrame:
    """Running mean and running percentiles of a sequence of Monte Carlo errors.

    Parameters
    ----------
    values : array_like
        Errors in sample order (1-D).
    q : (float, float)
        Lower and upper quantile, as fractions.

    Returns
    -------
    pandas.DataFrame
        ``n`` (1..len), ``mean``, ``lower``, ``upper``: statistics of the first ``n`` values
        (``pandas`` expanding windows, linear-interpolation quantiles).
    """
    s = pd.Series(np.asarray(values, float))
    return pd.DataFrame(
        {
            "n": np.arange(1, len(s) + 1),
            "mean": s.expanding().mean().to_numpy(),
            "lower": s.expanding().quantile(q[0]).to_numpy(),
            "upper": s.expanding().quantile(q[1]).to_numpy(),
        }
    )
