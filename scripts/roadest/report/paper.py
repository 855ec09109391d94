"""The paper's published values (Tables 3, 7 and 8), transcribed exactly, and its inconsistencies.

docs/modules.md (roadest.report.paper) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import math

import pandas as pd

from .captions import format_key

__all__ = [
    "CONDITIONS",
    "INCONSISTENCIES",
    "STATISTICS",
    "TABLES",
    "comparison_note",
    "order_violations",
    "table3",
    "table7",
    "table8",
]

STATISTICS = ("Min", "Average", "Max")
"""Row labels of the paper's Tables 3, 7 and 8, in printed order."""

# Table 3: rows (road, statistic), columns 20 % (m, k, c), 40 % (m, k, c), 60 % (m, k, c).
_TABLE3_ROWS = {
    ("A", "Min"): (0.70, 0.80, 1.02, 1.01, 1.20, 2.23, 1.13, 2.00, 2.85),
    ("A", "Average"): (0.94, 1.20, 1.64, 1.54, 1.73, 2.72, 3.02, 3.52, 4.78),
    ("A", "Max"): (1.25, 1.74, 2.25, 2.04, 2.26, 3.50, 2.31, 2.99, 4.02),
    ("C", "Min"): (0.90, 1.10, 1.70, 1.27, 1.64, 3.23, 1.50, 2.41, 3.92),
    ("C", "Average"): (1.18, 1.46, 2.17, 1.73, 2.09, 3.73, 2.23, 3.04, 4.19),
    ("C", "Max"): (1.75, 2.01, 2.70, 2.49, 3.01, 4.49, 3.02, 3.52, 4.78),
    ("E", "Min"): (1.17, 1.48, 2.42, 1.55, 2.00, 4.15, 1.90, 3.01, 4.99),
    ("E", "Average"): (1.56, 2.14, 2.80, 2.19, 2.83, 4.47, 2.83, 3.93, 5.16),
    ("E", "Max"): (2.27, 3.01, 3.31, 3.50, 3.90, 5.09, 4.05, 4.52, 5.71),
}
_TABLE3_COLUMNS = [(v, p) for v in (20.0, 40.0, 60.0) for p in ("m", "k", "c")]

# Table 7: rows statistic, columns road A (20, 50, 100 km/h), C (...), E (...).
_TABLE7_ROWS = {
    "Min": (1.5, 2.8, 3.5, 2.8, 3.8, 3.8, 3.8, 5.0, 5.0),
    "Average": (2.5, 3.4, 4.2, 3.5, 4.3, 4.4, 4.4, 5.2, 5.6),
    "Max": (3.5, 4.0, 5.0, 4.4, 5.2, 5.0, 5.0, 5.5, 6.2),
}
_TABLE7_COLUMNS = [(r, s) for r in "ACE" for s in (20.0, 50.0, 100.0)]

# Table 8: rows statistic, columns road A (0.9, 3.5, 9.5 dB), C (...), E (...).
_TABLE8_ROWS = {
    "Min": (3.8, 3.92, 3.95, 4.0, 4.90, 5.0, 6.0, 6.2, 7.1),
    "Average": (3.9, 4.46, 4.47, 4.9, 5.45, 5.5, 6.5, 6.6, 7.7),
    "Max": (4.0, 5.00, 5.00, 5.8, 6.60, 6.0, 7.0, 7.0, 8.3),
}
_TABLE8_COLUMNS = [(r, s) for r in "ACE" for s in (0.9, 3.5, 9.5)]

CONDITIONS = {
    "table3": {"speed_kmh": 54.0, "snr_db": math.inf},
    "table7": {"param": "mkc", "var_pct": 60.0, "snr_db": math.inf},
    "table8": {"param": "mkc", "var_pct": 60.0, "speed_kmh": 54.0},
}
"""Cell conditions of each published table. Table 3: V = 15 m/s (54 km/h, Section 2) and no
noise mentioned in Section 5.1. Table 7: "a 60 % variation of the three other uncertain
parameters", no noise mentioned. Table 8: the speed is not stated; 15 m/s (the paper's case
study) is assumed, and the variation is assumed to be the 60 % of m, k and c of Table 7."""

INCONSISTENCIES = (
    "Table 3, road A, 60 %: the Average row (3.02, 3.52, 4.78 for m, k, c) exceeds the Max row "
    "(2.31, 2.99, 4.02) in all three columns; the Average row is identical to road C's 60 % Max "
    "row (3.02, 3.52, 4.78), which suggests a copying error.",
    "Section 5.1 text: 'for the three uncertainty cases and the three variation values, the error "
    "did not exceed 5 %', but Table 3 prints 5.09 (road E, 40 % c, Max), 5.16 (road E, 60 % c, "
    "Average) and 5.71 (road E, 60 % c, Max).",
    "Section 5.1 text: 'for the mass sprung with 60 % variation, the maximum error goes from "
    "2.31 % to 5.71 %', but Table 3's road E 60 % m Max is 4.05; 5.71 is the damping (c) column.",
    "Section 5.1 text: 'for the stiffness parameter with 60 % variation, the maximum error climbs "
    "from 2.9 % to 4.52 %', but Table 3's road A 60 % k Max is 2.99.",
    "Section 5.1 text: 'the average error also passes from 0.94 % to 1.73 %' for the mass from 20 % "
    "to 60 % (road A), but Table 3's road A 60 % m Average is 3.02; 1.73 appears only as road C "
    "40 % m and road A 40 % k.",
    "Section 5.2 text: the largest error is for road E at 100 km/h 'having damping variation equal "
    "to 60 %', but the speed study varies m, k and c together by 60 %.",
    "Table 7 and Table 8 are captioned 'on road E' but print roads A, C and E.",
    "Section 5.2 text: the error increases with speed, but Table 7 road C's Max is 5.2 at 50 km/h "
    "and 5.0 at 100 km/h.",
    "Section 5.3 / Table 8: the error grows from 0.9 to 9.5 dB. If the dB were a signal-to-noise "
    "ratio, as the text says, a higher value would mean less noise and a smaller error; the trend "
    "reads as if the dB measured the noise. Table 8 road C's Max is also not monotone "
    "(5.8, 6.60, 6.0).",
    "The paper never defines the error metric or the frequency band behind Tables 3, 7 and 8, and "
    "its text does not state the number of Monte Carlo samples per cell.",
)
"""The paper's own inconsistencies, as read from its text and tables."""


def table3() -> pd.DataFrame:
    """The paper's Table 3 (errors for mass, stiffness and damping uncertainty, roads A, C, E).

    Returns
    -------
    pandas.DataFrame
        Columns ``road_class`` (str), ``param`` (``"m"``, ``"k"``, ``"c"``), ``var_pct``
        (float, percent), ``statistic`` (``"Min"``, ``"Average"``, ``"Max"``), ``value``
        (float, error in percent, as printed). 81 rows.
    """
    rows = [
        {"road_class": road, "param": p, "var_pct": v, "statistic": stat, "value": val}
        for (road, stat), values in _TABLE3_ROWS.items()
        for (v, p), val in zip(_TABLE3_COLUMNS, values, strict=True)
    ]
    return pd.DataFrame(rows)


def table7() -> pd.DataFrame:
    """The paper's Table 7 (speed impact; 60 % variation of m, k and c together).

    Returns
    -------
    pandas.DataFrame
        Columns ``road_class``, ``speed_kmh`` (float, km/h), ``statistic``, ``value``
        (float, error in percent, as printed). 27 rows.
    """
    rows = [
        {"road_class": road, "speed_kmh": s, "statistic": stat, "value": val}
        for stat, values in _TABLE7_ROWS.items()
        for (road, s), val in zip(_TABLE7_COLUMNS, values, strict=True)
    ]
    return pd.DataFrame(rows)


def table8() -> pd.DataFrame:
    """The paper's Table 8 (noise impact, its "wind variation [db]" read as SNR in dB).

    Returns
    -------
    pandas.DataFrame
        Columns ``road_class``, ``snr_db`` (float, dB), ``statistic``, ``value`` (float,
        error in percent, as printed). 27 rows.
    """
    rows = [
        {"road_class": road, "snr_db": s, "statistic": stat, "value": val}
        for stat, values in _TABLE8_ROWS.items()
        for (road, s), val in zip(_TABLE8_COLUMNS, values, strict=True)
    ]
    return pd.DataFrame(rows)


TABLES = {"table3": table3, "table7": table7, "table8": table8}
"""Published table name -> function returning it."""


def order_violations(table: pd.DataFrame) -> pd.DataFrame:
    """Cells of a published table where ``Min <= Average <= Max`` does not hold.

    Parameters
    ----------
    table : pandas.DataFrame
        A tidy table as returned by :func:`table3`, :func:`table7` or :func:`table8`.

    Returns
    -------
    pandas.DataFrame
        One row per offending cell: its keys and the ``Min``, ``Average``, ``Max`` values.
    """
    if not {"statistic", "value"} <= set(table.columns):
        raise ValueError(
            "table must have 'statistic' and 'value' columns (a table of roadest.paper)"
        )
    keys = [c for c in table.columns if c not in ("statistic", "value")]
    wide = table.pivot_table(index=keys, columns="statistic", values="value", aggfunc="first")
    wide = wide[list(STATISTICS)]
    bad = (wide["Min"] > wide["Average"]) | (wide["Average"] > wide["Max"])
    return wide[bad].reset_index().rename_axis(columns=None)


def comparison_note(name: str) -> str:
    """The caption's note on the paper's values beside ours in one of its tables.

    Parameters
    ----------
    name : str
        ``"table3"``, ``"table7"`` or ``"table8"`` (a key of :data:`TABLES`).

    Returns
    -------
    str
        Where the paper's values stand and at which conditions, that they are not a target
        (the paper states no metric), the cells where its Min <= Average <= Max fails
        (:func:`order_violations`) and its other inconsistencies that name the table.
    """
    if name not in TABLES:
        raise ValueError(f"name must be one of {', '.join(TABLES)}, got {name!r}")
    violations = order_violations(TABLES[name]())
    note = (
        f"Beside ours ('paper ICA' columns; 'paper (ICA)' in the CSV) are the paper's published ICA values (its {name.replace('table', 'Table ')}); "
        "the paper does not state its error metric or band, so they are for comparison, not a target"
    )
    cond = ", ".join(f"{format_key(k, v)}" for k, v in CONDITIONS[name].items())
    note += f"; they are placed only in cells at the paper's conditions ({cond})."
    if len(violations):
        cells = "; ".join(
            ", ".join(format_key(k, r[k]) for k in violations.columns if k not in STATISTICS)
            + f": Min {r['Min']:.2f}, Average {r['Average']:.2f}, Max {r['Max']:.2f}"
            for _, r in violations.iterrows()
        )
        note += f" The paper's table is inconsistent where its Average exceeds its Max ({cells})."
    number = name.replace("table", "Table ")
    others = [n for n in INCONSISTENCIES if number in n and "exceeds the Max row" not in n]
    if others:
        note += " Other inconsistencies of the paper: " + " ".join(others)
    return note
