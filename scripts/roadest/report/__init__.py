"""Tables and figures of the robustness study, from the tidy errors table.

docs/modules.md (roadest.report) has the model, the reasoning and the measurements.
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
