"""Labels and captions of the tables and figures: estimator names, cell keys, conditions."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import pandas as pd

from .summary import CELL_KEYS, METRIC_LABELS

ORACLE_LABEL = "(oracle: uses the true road)"
"""Appended to every oracle estimator's name in tables and figures."""
PARAM_LABELS = {
    "m": "sprung mass m1",
    "k": "suspension stiffness k1",
    "c": "damping c1",
    "mkc": "m1, k1 and c1 together",
}
"""Uncertain parameter set -> what it varies."""
KEY_NAMES = {
    "road_class": "road class",
    "param": "uncertain parameter",
    "var_pct": "variation (+-)",
    "speed_kmh": "speed",
    "snr_db": "SNR",
}
"""Cell key -> its name in captions."""
COUNTS_NOTE = (
    "Flagged samples (estimator failed or did not converge, or a non-finite metric) are excluded "
    "from every statistic and counted ('flagged'); 'n' counts all samples of the cell; 'bounded' "
    "counts vehicle draws clipped to stay physical; 'IRI error' is the mean |IRI error| (%) and "
    "'class hit' the share (%) of samples whose estimated ISO 8608 class is the true one, over "
    "the non-flagged samples."
)
"""What the count columns of Tables 3 to 8 mean (the default of :func:`caption`)."""


def estimator_label(name: str, oracle: bool) -> str:
    """An estimator's name as shown in tables and figures; oracles carry :data:`ORACLE_LABEL`."""
    return f"{name} {ORACLE_LABEL}" if oracle else str(name)


def is_oracle_name(name: str) -> bool:
    from .. import estimators

    return (
        estimators.is_oracle(name) if name in estimators.REGISTRY else str(name).endswith("_oracle")
    )


def format_key(key: str, value) -> str:
    """A cell key's value as a label: ``20%``, ``54 km/h``, ``9.5 dB`` / ``clean``, ``A``."""
    if key == "var_pct":
        return f"{float(value):g}%"
    if key == "speed_kmh":
        return f"{float(value):g} km/h"
    if key == "snr_db":
        return "clean" if math.isinf(float(value)) else f"{float(value):g} dB"
    return str(value)


def condition_specs(conditions: Mapping | None) -> dict[str, dict]:
    """A checked config's ``conditions`` (:func:`roadest.config.validate` checks them) as
    name -> spec, each with an optional ``description``; ``None`` is an empty mapping."""
    return {str(k): dict(v or {}) for k, v in (conditions or {}).items()}


def condition_label(name: str, conditions: Mapping | None = None) -> str:
    """A condition as a caption shows it: ``name (description)``, or its name without one."""
    desc = condition_specs(conditions).get(str(name), {}).get("description")
    return f"{name} ({desc.strip()})" if desc and desc.strip() else str(name)


def _describe_fixed(cells: pd.DataFrame, skip: Sequence[str]) -> str:
    parts = []
    for key in CELL_KEYS:
        if key in skip:
            continue
        values = list(pd.unique(cells[key]))
        label = ", ".join(format_key(key, v) for v in values)
        name = KEY_NAMES[key]
        if key == "param":
            label = ", ".join(f"{v} ({PARAM_LABELS.get(v, v)})" for v in values)
        parts.append(f"{name} {label}")
    return "; ".join(parts)


def caption(
    title: str,
    metric: str,
    band: tuple[float, float],
    summary: pd.DataFrame,
    cells: pd.DataFrame,
    skip: Sequence[str] = (),
    paper_note: str | None = None,
    sensors: str | None = None,
    counts_note: str = COUNTS_NOTE,
) -> str:
    """The caption that heads a table file: metric, band, unit, oracles, counts, the paper.

    Parameters
    ----------
    title : str
        ``"Table N. What it shows"``, without the final full stop.
    metric : str
        Headline metric (a key of :data:`~roadest.report.summary.METRIC_LABELS`).
    band : (float, float)
        Band of the metric, cycles/m.
    summary : pandas.DataFrame
        Output of :func:`~roadest.report.summary.summarize` for the table (names the oracles).
    cells : pandas.DataFrame
        The table's cells; the keys not in ``skip`` are described as fixed.
    skip : sequence of str
        Cell keys that vary across the table (not described).
    paper_note : str, optional
        The last sentences: how the table stands to the paper.
    sensors : str, optional
        The sensor set of the errors table.
    counts_note : str
        What the count columns mean (default :data:`COUNTS_NOTE`).
    """
    desc, unit = METRIC_LABELS[metric]
    oracles = sorted(pd.unique(summary.loc[summary["oracle"].astype(bool), "estimator"]))
    unit_text = "errors are in percent" if unit == "%" else f"{metric} is unitless"
    band_text = (
        f"band {band[0]:g} to {band[1]:g} cycles/m (wavelengths {1 / band[1]:g} to {1 / band[0]:g} m)"
        + (
            " (the band of the ISO class fits; rms_error itself is full band)"
            if metric == "rms_error"
            else ""
        )
    )
    text = [
        f"{title}.",
        f"Metric: {metric} ({desc}), {band_text}, on the central window of each run; {unit_text}.",
    ]
    fixed = _describe_fixed(cells, skip)
    if fixed:
        text.append(f"Cells: {fixed}" + (f"; sensors {sensors}." if sensors else "."))
    text.append(
        "Oracle rows: "
        + (", ".join(f"{o} {ORACLE_LABEL}" for o in oracles) if oracles else "none")
        + "; an oracle uses the true road and no real vehicle can run it."
    )
    text.append(counts_note)
    if paper_note:
        text.append(paper_note)
    return " ".join(text)
