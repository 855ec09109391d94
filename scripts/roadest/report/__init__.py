"""Tables and figures of the robustness study, from the tidy errors table.

The errors table has one row per (cell, sample, estimator) with the columns of the shared
data contract: the cell keys :data:`CELL_KEYS`, ``estimator``, ``oracle``, ``sample``,
``flag``, ``bounded``, the metrics of :mod:`roadest.metrics` (percent), ``iri_error``
(percent, signed) and ``class_hit`` (bool), and optionally ``condition`` (the realism
condition, a string; ``"paper"`` for every row of a table without it). Which cells belong to a
study comes from the config's ``studies`` mapping, ``{study: {road_classes, parameters,
variations_pct, speeds_kmh, snr_db}}`` and, for the realism study, ``conditions``: a study's
cells are the product of its lists (a study without ``conditions`` is at ``["paper"]``).

Statistics per cell and estimator (:func:`summarize`): samples whose ``flag`` is set (the
estimator failed or did not converge) or whose headline metric is not finite are excluded
from every error statistic and counted (``flagged``); ``bounded`` counts the samples whose
vehicle draw was clipped to stay physical. ``iri_error`` is the mean of ``|iri_error|``
(percent) and ``class_hit`` the share of samples whose estimated ISO 8608 class is the true
one (percent), both over the samples that are not flagged.

:func:`write_tables` writes the paper's Tables 3 to 8, and Table 9 of the realism study when
the config has one (CSV, Markdown, LaTeX), and :func:`write_figures` the figures (PNG and
PDF); the figure functions (:func:`fig_observed`, :func:`fig_profiles`, :func:`fig_road_psd`,
:func:`fig_convergence`, :func:`fig_error_distribution`, :func:`fig_realism`) each return a
:class:`matplotlib.figure.Figure`, built directly (no pyplot, no global state), so they render
with the Agg canvas on any machine and never open a window.

Modules: :mod:`~roadest.report.summary` (study cells, selection, statistics),
:mod:`~roadest.report.captions` (labels and captions), :mod:`~roadest.report.paper` (the
paper's published values, its inconsistencies and the caption's comparison note),
:mod:`~roadest.report.tables` (tables and their files) and :mod:`~roadest.report.figures`.
Every public name is available from ``roadest.report``; the figure names load
:mod:`~roadest.report.figures`, and so matplotlib, on first use only, so the tables job never
imports matplotlib.
"""

from __future__ import annotations

from . import paper
from .captions import (
    COUNTS_NOTE,
    KEY_NAMES,
    ORACLE_LABEL,
    PARAM_LABELS,
    caption,
    condition_label,
    condition_specs,
    estimator_label,
    format_key,
)
from .summary import (
    CELL_KEYS,
    CONDITION,
    METRIC_LABELS,
    PAPER_CONDITION,
    REALISM,
    REQUIRED_COLUMNS,
    STUDIES,
    STUDY_KEYS,
    conditions_of,
    default_convergence_cells,
    running_statistics,
    select_study,
    study_cells,
    study_conditions,
    summarize,
)
from .tables import (
    GRID_STATS,
    QUANTILE_STATS,
    REALISM_STATS,
    grid_table,
    quantile_table,
    realism_caption,
    realism_table,
    write_tables,
)

_FIGURE_NAMES = (
    "STYLE",
    "fig_convergence",
    "fig_error_distribution",
    "fig_observed",
    "fig_profiles",
    "fig_realism",
    "fig_road_psd",
    "figure_samples",
    "save_figure",
    "write_figures",
)

__all__ = [
    "CELL_KEYS",
    "CONDITION",
    "COUNTS_NOTE",
    "GRID_STATS",
    "KEY_NAMES",
    "METRIC_LABELS",
    "ORACLE_LABEL",
    "PAPER_CONDITION",
    "PARAM_LABELS",
    "QUANTILE_STATS",
    "REALISM",
    "REALISM_STATS",
    "REQUIRED_COLUMNS",
    "STUDIES",
    "STUDY_KEYS",
    "caption",
    "condition_specs",
    "condition_label",
    "conditions_of",
    "default_convergence_cells",
    "estimator_label",
    "format_key",
    "grid_table",
    "paper",
    "quantile_table",
    "realism_caption",
    "realism_table",
    "running_statistics",
    "select_study",
    "study_cells",
    "study_conditions",
    "summarize",
    "write_tables",
    *_FIGURE_NAMES,
]


def __getattr__(name: str):
    """The figure functions, loaded (with matplotlib) on first use."""
    if name in _FIGURE_NAMES:
        from . import figures

        value = getattr(figures, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
