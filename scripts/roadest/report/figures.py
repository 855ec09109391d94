"""The study's figures: Figs. 4 and 5, road PSDs, Monte Carlo convergence, error
distributions and the realism study's errors per condition.

Every figure function returns a :class:`matplotlib.figure.Figure` built directly (no pyplot,
no global state), so it renders with the Agg canvas on any machine and never opens a window;
:func:`save_figure` writes PNG and PDF under the report's style (:data:`STYLE`).
"""

from __future__ import annotations

import functools
import os
import textwrap
from collections.abc import Mapping, Sequence

import matplotlib
import matplotlib.lines
import matplotlib.patches
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.backends.backend_pdf import FigureCanvasPdf
from matplotlib.figure import Figure

from .. import iso8608, metrics
from ..artifact_files import atomic_path
from .captions import (
    ORACLE_LABEL,
    PARAM_LABELS,
    condition_label,
    condition_specs,
    estimator_label,
    format_key,
    is_oracle_name,
)
from .plots import shade_iso_class
from .summary import (
    CELL_KEYS,
    CONDITION,
    METRIC_LABELS,
    PAPER_CONDITION,
    REALISM,
    STUDIES,
    cell_rows,
    check_errors,
    default_convergence_cells,
    extra_estimators,
    running_statistics,
    select_study,
    study_cells,
    summarize,
)
from .tables import realism_table

STYLE = {
    "font.size": 10,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "legend.fontsize": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "savefig.dpi": 150,
}
"""rcParams of every figure (font sizes, grid, resolution)."""
_CANVASES = {"png": FigureCanvasAgg, "pdf": FigureCanvasPdf}
"""The canvas that writes each format of :func:`save_figure`."""


def _colors(names: Sequence[str]) -> dict[str, tuple]:
    cmap = matplotlib.colormaps["tab10"]
    return {n: cmap(i % 10) for i, n in enumerate(names)}


def _styled(func):
    """Run a figure builder under the report's rcParams (font sizes, grid)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with matplotlib.rc_context(STYLE):
            return func(*args, **kwargs)

    return wrapper


@_styled
def fig_observed(observed: Mapping[str, tuple[np.ndarray, np.ndarray]]) -> Figure:
    """Fig. 4: the observed sprung-mass acceleration against time, one panel per road class.

    Parameters
    ----------
    observed : mapping
        Road class -> ``(t, a1)``: time, s, and sprung-mass acceleration, m/s^2 (1-D arrays
        of equal length).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not observed:
        raise ValueError("observed must map at least one road class to (t, a1)")
    fig = Figure(figsize=(7.5, 1.9 * len(observed) + 0.6), layout="constrained")
    axes = fig.subplots(len(observed), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (road, (t, a1)) in zip(axes, observed.items()):
        t, a1 = np.asarray(t, float), np.asarray(a1, float)
        if t.shape != a1.shape or t.ndim != 1:
            raise ValueError(
                f"observed[{road!r}] must be (t, a1) 1-D arrays of equal length, got {t.shape}, {a1.shape}"
            )
        ax.plot(t, a1, lw=0.6, color="C0")
        ax.set_ylabel("a1 (m/s²)")
        ax.set_title(
            f"Road class {road}: sprung-mass acceleration (rms {np.sqrt(np.mean(a1**2)):.3g} m/s²)"
        )
    axes[-1].set_xlabel("Time (s)")
    return fig


@_styled
def fig_profiles(
    profiles: Mapping[tuple[str, str], tuple[np.ndarray, np.ndarray, np.ndarray]],
    note: str | None = None,
) -> Figure:
    """Fig. 5: true against estimated road profiles, rows road classes, columns estimators.

    Parameters
    ----------
    profiles : mapping
        ``(road_class, estimator)`` -> ``(x, true, est)``: distance, m, true and estimated
        elevation, m (1-D arrays of equal length). Oracle estimators are labelled in the titles.
    note : str, optional
        A line above the panels saying what is drawn (e.g. the band the profiles are limited to).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not profiles:
        raise ValueError("profiles must map at least one (road_class, estimator) to (x, true, est)")
    roads = list(dict.fromkeys(k[0] for k in profiles))
    ests = list(dict.fromkeys(k[1] for k in profiles))
    colors = _colors(ests)
    fig = Figure(figsize=(3.6 * len(ests) + 0.6, 2.3 * len(roads) + 0.6), layout="constrained")
    axes = fig.subplots(len(roads), len(ests), squeeze=False, sharex=True)
    for i, road in enumerate(roads):
        for j, est in enumerate(ests):
            ax = axes[i, j]
            if (road, est) not in profiles:
                ax.set_axis_off()
                continue
            x, true, est_road = (np.asarray(a, float) for a in profiles[(road, est)])
            if not (x.shape == true.shape == est_road.shape) or x.ndim != 1:
                raise ValueError(
                    f"profiles[{(road, est)!r}] must be (x, true, est) 1-D arrays of equal length"
                )
            ax.plot(x, 1e3 * true, color="k", lw=0.8, label="true")
            ax.plot(x, 1e3 * est_road, color=colors[est], lw=0.8, alpha=0.85, label="estimated")
            oracle = is_oracle_name(est)
            ax.set_title(
                f"Road {road}, {est}" + ("\n" + ORACLE_LABEL if oracle else ""),
                color="firebrick" if oracle else "k",
            )
            if j == 0:
                ax.set_ylabel("Elevation (mm)")
            if i == len(roads) - 1:
                ax.set_xlabel("Distance (m)")
    handles = [matplotlib.lines.Line2D([], [], color="k", lw=1, label="true road")]
    handles += [
        matplotlib.lines.Line2D([], [], color=colors[e], lw=1, label=f"estimated: {e}")
        for e in ests
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles))
    if note:
        fig.suptitle(note, fontsize="medium")
    return fig


@_styled
def fig_road_psd(
    roads: Mapping[str, tuple[float, np.ndarray]], band: tuple[float, float] | None = None
) -> Figure:
    """PSD of the generated roads against the ISO 8608 class bands (log-log).

    Parameters
    ----------
    roads : mapping
        Road class -> ``(dx, profiles)``: spacing, m, and elevations, m, shape ``(samples, n)``
        or ``(n,)``. The mean Welch PSD (:func:`roadest.iso8608.psd`) over the samples is drawn.
    band : (float, float), optional
        Comparison band of the metrics, cycles/m, marked by vertical lines.

    Returns
    -------
    matplotlib.figure.Figure
        Shaded: each shown class's Gd(n0) limits (:func:`roadest.report.plots.class_limits`)
        times ``(n/n0)^-2`` over the ISO band; dashed: the class's geometric mean.
    """
    if not roads:
        raise ValueError("roads must map at least one road class to (dx, profiles)")
    fig = Figure(figsize=(7.0, 5.0), layout="constrained")
    ax = fig.subplots()
    n_iso = np.geomspace(*iso8608.ISO_BAND, 200)
    colors = _colors(list(roads))
    for road, (dx, prof) in roads.items():
        road_class = str(road).upper()
        if road_class not in iso8608.GD_N0:
            raise ValueError(f"roads keys must be ISO 8608 classes A to H, got {road!r}")
        c = colors[road]
        shade_iso_class(ax, n_iso, road_class, c, 0.18, label=f"ISO 8608 class {road_class} band")
        ax.plot(
            n_iso,
            iso8608.psd_level(n_iso, iso8608.GD_N0[road_class]),
            color=c,
            ls="--",
            lw=0.9,
            label=f"class {road_class} geometric mean",
        )
        n, g = iso8608.psd(np.atleast_2d(np.asarray(prof, float)), float(dx))
        g = np.mean(np.atleast_2d(g), axis=0)
        keep = (n >= iso8608.ISO_BAND[0]) & (n <= iso8608.ISO_BAND[1])
        count = np.atleast_2d(prof).shape[0]
        ax.plot(
            n[keep],
            g[keep],
            color=c,
            lw=1.3,
            label=f"generated class {road_class} (mean of {count})",
        )
    if band is not None:
        for b in band:
            ax.axvline(b, color="0.4", lw=0.8, ls=":")
        ax.text(
            band[0],
            0.98,
            " metric band",
            transform=ax.get_xaxis_transform(),
            va="top",
            fontsize=8,
            color="0.3",
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(iso8608.ISO_BAND[0] * 0.8, iso8608.ISO_BAND[1] * 1.25)
    top = max(
        iso8608.psd_level(iso8608.ISO_BAND[0], iso8608.GD_N0[str(r).upper()] * 2) for r in roads
    )
    bottom = min(
        iso8608.psd_level(iso8608.ISO_BAND[1], iso8608.GD_N0[str(r).upper()] / 2) for r in roads
    )
    ax.set_ylim(bottom / 10, top * 10)
    ax.set_xlabel("Spatial frequency n (cycles/m)")
    ax.set_ylabel("Displacement PSD Gd(n) (m³)")
    ax.set_title("Generated roads (Welch PSD) against the ISO 8608 class bands")
    ax.legend(loc="lower left", ncol=2, fontsize=8)
    return fig


def _cell_title(cell: Mapping) -> str:
    return ", ".join(
        f"{format_key(k, cell[k])}" if k != "param" else f"param {cell[k]}"
        for k in CELL_KEYS
        if k in cell
    )


@_styled
def fig_convergence(
    errors: pd.DataFrame,
    studies: Mapping,
    metric: str = "relative_error",
    cells: Sequence[Mapping] | None = None,
) -> Figure:
    """Monte Carlo convergence: running mean and 5/95 percentiles against the number of samples.

    Parameters
    ----------
    errors : pandas.DataFrame
        The errors table.
    studies : mapping
        ``config["studies"]``; picks the default cells (:func:`default_convergence_cells`).
    metric : str
        Headline metric.
    cells : sequence of mapping, optional
        Cells to show (cell key -> value); default one per study. A cell without
        ``condition`` is at condition ``"paper"``.

    Returns
    -------
    matplotlib.figure.Figure
        Rows cells, columns estimators; flagged samples are left out (their count is in the title).
    """
    check_errors(errors, metric)
    cells = list(cells) if cells is not None else default_convergence_cells(studies)
    ests = list(pd.unique(errors["estimator"]))
    oracle_of = errors.groupby("estimator", sort=False)["oracle"].first().to_dict()
    colors = _colors(ests)
    desc, unit = METRIC_LABELS[metric]
    fig = Figure(figsize=(3.3 * len(ests) + 0.6, 2.5 * len(cells) + 0.8), layout="constrained")
    axes = fig.subplots(len(cells), len(ests), squeeze=False)
    for i, cell in enumerate(cells):
        rows = cell_rows(errors, {CONDITION: PAPER_CONDITION, **cell})
        for j, est in enumerate(ests):
            ax = axes[i, j]
            r = rows[rows["estimator"] == est].sort_values("sample")
            bad = r["flag"].astype(bool) | ~np.isfinite(r[metric].astype(float))
            stats = running_statistics(r.loc[~bad, metric].to_numpy())
            c = colors[est]
            ax.fill_between(
                stats["n"],
                stats["lower"],
                stats["upper"],
                color=c,
                alpha=0.2,
                lw=0,
                label="running 5-95 %",
            )
            ax.plot(stats["n"], stats["mean"], color=c, lw=1.4, label="running mean")
            ax.plot(stats["n"], stats["lower"], color=c, lw=0.7, ls="--")
            ax.plot(stats["n"], stats["upper"], color=c, lw=0.7, ls="--")
            label = estimator_label(est, bool(oracle_of[est]))
            ax.set_title(
                f"{label.replace(' (', chr(10) + '(')}\n{_cell_title(cell)}\n"
                f"{int((~bad).sum())} samples used, {int(bad.sum())} flagged",
                fontsize=8.5,
                color="firebrick" if oracle_of[est] else "k",
            )
            if i == len(cells) - 1:
                ax.set_xlabel("Number of (non-flagged) samples")
            if j == 0:
                ax.set_ylabel(f"{metric}" + (f" ({unit})" if unit else ""))
            if i == 0 and j == 0:
                ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"Monte Carlo convergence of the {desc}")
    return fig


_AXIS_NAMES = {
    "road_class": "road class",
    "var_pct": "variation",
    "speed_kmh": "speed",
    "snr_db": "SNR",
    "param": "parameter",
    CONDITION: "condition",
}
"""How the error distribution's x axis names each cell key."""
_BOX_STYLE = {
    "whis": (5, 95),
    "showfliers": False,
    "showmeans": True,
    "patch_artist": True,
    "manage_ticks": False,
    "meanprops": {
        "marker": "o",
        "markerfacecolor": "white",
        "markeredgecolor": "k",
        "markersize": 3,
    },
    "medianprops": {"color": "k", "lw": 1},
}
"""The boxes of the error distribution: quartiles, whiskers at 5 and 95 %, a white mean dot."""


def _boxes(rows: pd.DataFrame, metric: str, ests: list, g: int, width: float) -> list[tuple]:
    """``(values, position, estimator)`` of each box of group ``g``: one per estimator with
    rows in the cell's ``rows`` (non-flagged)."""
    boxes = []
    for j, est in enumerate(ests):
        v = rows.loc[rows["estimator"] == est, metric].astype(float).to_numpy()
        if len(v):
            boxes.append((v, g + (j - (len(ests) - 1) / 2) * width, est))
    return boxes


def _draw_boxes(ax, boxes: list[tuple], width: float, colors) -> None:
    """Draw ``boxes`` (:func:`_boxes`) on ``ax`` in one :meth:`~matplotlib.axes.Axes.boxplot`
    call (each box's artists in the order of one call per box), each in its estimator's
    colour."""
    if not boxes:
        return
    values, positions, ests = zip(*boxes)
    bp = ax.boxplot(list(values), positions=list(positions), widths=width * 0.85, **_BOX_STYLE)
    for box, est in zip(bp["boxes"], ests):
        box.set(facecolor=colors[est], alpha=0.75)


def _box_legend(ests, oracle_of, colors) -> list:
    """The error distribution's legend: one patch per estimator, oracles labelled."""
    return [
        matplotlib.patches.Patch(
            facecolor=colors[e], alpha=0.75, label=estimator_label(e, bool(oracle_of[e]))
        )
        for e in ests
    ]


@_styled
def fig_error_distribution(
    errors: pd.DataFrame,
    study: Mapping,
    metric: str = "relative_error",
    name: str = "study",
    others=(),
) -> Figure:
    """Error distribution per cell of a study: box plots per estimator (whiskers 5-95 %).

    Parameters
    ----------
    errors : pandas.DataFrame
        The errors table.
    study : mapping
        One study of ``config["studies"]``.
    metric : str
        Headline metric.
    name : str
        The study's name, for titles.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per uncertain parameter if the study has several; in each, groups of boxes
        per cell (the study's varying keys, the realism condition among them), one box per
        estimator; boxes are the quartiles,
        whiskers the 5th and 95th percentiles, the white dot the mean; flagged samples excluded.
        A log scale is used when the errors are positive and span more than a decade.
    """
    check_errors(errors, metric)
    cells = study_cells(study, name)
    data = select_study(errors, study, name, others)
    ests = list(pd.unique(data["estimator"]))
    oracle_of = data.groupby("estimator", sort=False)["oracle"].first().to_dict()
    colors = _colors(list(pd.unique(errors["estimator"])))
    facet = "param" if cells["param"].nunique() > 1 else None
    keys = (*CELL_KEYS, CONDITION) if CONDITION in cells.columns else CELL_KEYS
    group_keys = [k for k in keys if k != facet and (cells[k].nunique() > 1 or k == "road_class")]
    facets = list(pd.unique(cells[facet])) if facet else [None]
    n_groups = len(cells.drop_duplicates(group_keys)) if group_keys else 1
    desc, unit = METRIC_LABELS[metric]
    width_in = max(7.0, 0.22 * len(ests) * n_groups + 2.0)
    if CONDITION in group_keys:  # condition names are long tick labels
        width_in = max(width_in, 1.15 * n_groups + 1.5)
    fig = Figure(figsize=(width_in, 2.8 * len(facets) + 0.9), layout="constrained")
    axes = fig.subplots(len(facets), 1, squeeze=False, sharey=True)[:, 0]
    ok = data[~(data["flag"].astype(bool) | ~np.isfinite(data[metric].astype(float)))]
    values = ok[metric].astype(float)
    log = bool(len(values) and values.min() > 0 and values.max() / values.min() > 10)
    width = 0.8 / max(len(ests), 1)
    for ax, fval in zip(axes, facets):
        sub_cells = cells[cells[facet] == fval] if facet else cells
        groups = sub_cells.drop_duplicates(group_keys)[group_keys].to_dict("records")
        boxes = []
        for g, group in enumerate(groups):
            rows = cell_rows(ok, {**group, **({facet: fval} if facet else {})})
            boxes += _boxes(rows, metric, ests, g, width)
        _draw_boxes(ax, boxes, width, colors)
        ax.set_xticks(range(len(groups)))
        ax.set_xticklabels(["\n".join(format_key(k, grp[k]) for k in group_keys) for grp in groups])
        ax.set_xlim(-0.6, len(groups) - 0.4)
        if log:
            ax.set_yscale("log")
        ax.set_ylabel(f"{metric}" + (f" ({unit})" if unit else ""))
        if facet:
            ax.set_title(f"Uncertain parameter {fval} ({PARAM_LABELS.get(fval, fval)})")
    axes[-1].set_xlabel(" / ".join(_AXIS_NAMES[k] for k in group_keys))
    handles = _box_legend(ests, oracle_of, colors)
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(ests), 4))
    fixed = _cell_title(
        {k: cells[k].iloc[0] for k in CELL_KEYS if k not in group_keys and k != facet}
    )
    head = f"{name.capitalize()} study: {desc} per cell" + (f" ({fixed})" if fixed else "")
    fig.suptitle(
        textwrap.fill(head, width=int(fig.get_figwidth() * 13))
        + "\nbox: quartiles, whiskers: 5th-95th percentiles, dot: mean; flagged samples excluded",
        fontsize=10,
    )
    return fig


def save_figure(fig: Figure, stem: str) -> list[str]:
    """Save ``fig`` as ``stem``.png and ``stem``.pdf (written to a temporary name, then renamed).

    Each format's canvas draws the figure once, laying it out (the figure's layout engine)
    in that draw: the files :meth:`~matplotlib.figure.Figure.savefig` writes, without the
    extra draw savefig makes to lay a figure out before drawing it. As in savefig, the
    figure is at the saving resolution while each format is drawn, at its own otherwise.
    """
    os.makedirs(os.path.dirname(stem) or ".", exist_ok=True)
    canvas, dpi = fig.canvas, fig.dpi
    paths = []
    try:
        with matplotlib.rc_context(STYLE):
            for ext, canvas_class in _CANVASES.items():
                path = f"{stem}.{ext}"
                fig.set_dpi(matplotlib.rcParams["savefig.dpi"])
                try:
                    with atomic_path(path) as tmp:
                        getattr(canvas_class(fig), f"print_{ext}")(tmp)
                finally:
                    fig.set_dpi(dpi)  # the PDF canvas leaves 72
                paths.append(path)
    finally:
        fig.set_canvas(canvas)
    return paths


def _realism_bars(ax, table, ests, raw, groups, row_keys, width, colors) -> None:
    """Per estimator, a bar at each group's mean and a diamond at its max (oracles hatched)."""
    for j, (label, oracle) in enumerate(ests):
        block = table.xs(label, level="estimator").droplevel("oracle")
        block = block.reindex(
            pd.MultiIndex.from_tuples(groups, names=row_keys)
            if len(row_keys) > 1
            else pd.Index([g[0] for g in groups], name=row_keys[0])
        )
        x = np.arange(len(groups)) + (j - (len(ests) - 1) / 2) * width
        c = colors[raw[label]]
        ax.bar(
            x,
            block["mean"].to_numpy(float),
            width * 0.9,
            color=c,
            alpha=0.8,
            hatch="///" if oracle else None,
            edgecolor="firebrick" if oracle else c,
            lw=0.6,
            label=f"{label}: mean",
        )
        ax.plot(
            x,
            block["max"].to_numpy(float),
            ls="none",
            marker="D",
            markersize=4.5,
            markerfacecolor=c,
            markeredgecolor="k",
            label=f"{label}: max",
        )


def _realism_legend(ests, raw, colors) -> list:
    """The realism figure's legend: one patch per estimator (oracles hatched), and the max."""
    handles = [
        matplotlib.patches.Patch(
            facecolor=colors[raw[label]],
            alpha=0.8,
            hatch="///" if oracle else None,
            edgecolor="firebrick" if oracle else colors[raw[label]],
            label=label,
        )
        for label, oracle in ests
    ]
    handles.append(
        matplotlib.lines.Line2D(
            [], [], ls="none", marker="D", color="0.6", markeredgecolor="k", label="max"
        )
    )
    return handles


@_styled
def fig_realism(
    errors: pd.DataFrame,
    study: Mapping,
    metric: str = "relative_error",
    conditions: Mapping | None = None,
    name: str = REALISM,
    others=(),
) -> Figure:
    """The realism study (Table 9): each estimator's mean and max error per condition.

    Parameters
    ----------
    errors : pandas.DataFrame
        The errors table (its ``condition`` column names each row's realism condition).
    study : mapping
        ``config["studies"]["realism"]``, whose ``conditions`` list gives the conditions and
        their order.
    metric : str
        Headline metric.
    conditions : mapping, optional
        ``config["conditions"]``; the conditions' descriptions are listed under the axes.
    name : str
        The study's name, for messages.

    Returns
    -------
    matplotlib.figure.Figure
        One group per row of Table 9 (:func:`~roadest.report.tables.realism_table`: a
        condition, and the varying cell keys if the study has more than one cell); in it, one
        bar per estimator at the mean over the non-flagged samples and a black-edged diamond at
        the max. Oracle estimators' bars are hatched and labelled :data:`ORACLE_LABEL` in the
        legend. The y axis is logarithmic (linear if a value is not positive, as a signed
        metric can be).
    """
    check_errors(errors, metric)
    descriptions = condition_specs(conditions)
    cells = study_cells(study, name)
    table = realism_table(summarize(select_study(errors, study, name, others), metric), cells)
    labels = table.index.get_level_values("estimator")
    oracles = table.index.get_level_values("oracle")
    ests = list(dict.fromkeys(zip(labels, oracles)))  # (label, oracle) in table order
    raw = {
        label: label.removesuffix(" " + ORACLE_LABEL) if oracle else label for label, oracle in ests
    }
    colors = _colors(list(pd.unique(errors["estimator"])))
    row_keys = list(table.index.names[2:])
    groups = list(dict.fromkeys(tuple(r[2:]) for r in table.index))
    desc, unit = METRIC_LABELS[metric]
    values = table[["mean", "max"]].to_numpy(float)
    finite = values[np.isfinite(values)]
    log = bool(len(finite) and finite.min() > 0)
    width = 0.8 / max(len(ests), 1)
    fig = Figure(figsize=(max(7.0, 0.3 * len(ests) * len(groups) + 3.5), 4.8), layout="constrained")
    ax = fig.subplots()
    _realism_bars(ax, table, ests, raw, groups, row_keys, width, colors)
    many = len(groups) > 5
    ax.set_xticks(
        range(len(groups)),
        ["\n".join(format_key(k, v) for k, v in zip(row_keys, g)) for g in groups],
        rotation=25 if many else 0,
        ha="right" if many else "center",
    )
    ax.set_xlim(-0.6, len(groups) - 0.4)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("Realism condition")
    ax.set_ylabel(f"{metric}" + (f" ({unit})" if unit else ""))
    handles = _realism_legend(ests, raw, colors)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fixed = _cell_title({k: cells[k].iloc[0] for k in CELL_KEYS if cells[k].nunique() == 1})
    ax.set_title(
        textwrap.fill(
            f"Realism study: {desc} per condition ({fixed}); bar: mean, diamond: max, "
            "over the non-flagged samples",
            width=int(fig.get_figwidth() * 10),
        )
    )
    _list_conditions(fig, table, descriptions)
    return fig


def _list_conditions(fig: Figure, table: pd.DataFrame, descriptions: Mapping) -> None:
    """The conditions' descriptions under the realism figure's axes (when any has one)."""
    shown = list(dict.fromkeys(table.index.get_level_values(CONDITION)))
    listed = [condition_label(c, descriptions) for c in shown]
    if listed != shown:
        fig.supxlabel(
            textwrap.fill("Conditions: " + "; ".join(listed), width=int(fig.get_figwidth() * 15)),
            fontsize=8,
        )


def write_figures(
    errors: pd.DataFrame,
    samples: Mapping,
    studies: Mapping,
    outdir: str,
    headline_metric: str = "relative_error",
    band: tuple[float, float] | None = None,
    conditions: Mapping | None = None,
) -> list[str]:
    """Write every figure of the study as PNG and PDF into ``outdir``.

    Parameters
    ----------
    errors : pandas.DataFrame
        The errors table.
    samples : mapping
        ``{"observed": {road_class: (t, a1)}, "profiles": {(road_class, estimator): (x, true,
        est)}, "roads": {road_class: (dx, profiles_2d)}}``; see the figure functions for units.
    studies : mapping
        ``config["studies"]``.
    outdir : str
        Directory of the figures (created if needed).
    headline_metric : str
        Metric of the convergence, distribution and realism figures.
    band : (float, float), optional
        Metric band, cycles/m, marked on the PSD figure.
    conditions : mapping, optional
        ``config["conditions"]``, whose descriptions the realism figure lists.

    Returns
    -------
    list of str
        ``fig4_observed``, ``fig5_profiles``, ``fig_road_psd``, ``fig_convergence`` and
        ``fig_errors_<study>`` for each study (the paper's three, then ``realism``), then
        ``fig_realism`` if ``studies`` has ``realism``, each ``.png`` and ``.pdf``.
    """
    check_errors(errors, headline_metric)
    missing = [k for k in ("observed", "profiles", "roads") if k not in samples]
    if missing:
        raise ValueError(
            f"samples lacks {', '.join(missing)}; it must hold observed, profiles and roads"
        )
    conditions = condition_specs(conditions)
    others = extra_estimators(studies)  # each figure shows them where their study runs them
    if band is None:
        band = tuple(errors.attrs.get("band_cycles_per_m", metrics.DEFAULT_BAND))
    figures = {
        "fig4_observed": lambda: fig_observed(samples["observed"]),
        "fig5_profiles": lambda: fig_profiles(samples["profiles"], samples.get("profiles_note")),
        "fig_road_psd": lambda: fig_road_psd(samples["roads"], band),
        "fig_convergence": lambda: fig_convergence(
            errors[~errors["estimator"].isin(others)], studies, headline_metric
        ),
    }
    for name in (*STUDIES, REALISM):
        if name in studies:
            figures[f"fig_errors_{name}"] = lambda name=name: fig_error_distribution(
                errors, studies[name], headline_metric, name, others
            )
    if REALISM in studies:
        figures["fig_realism"] = lambda: fig_realism(
            errors, studies[REALISM], headline_metric, conditions, others=others
        )
    paths: list[str] = []
    for stem, build in figures.items():
        paths += save_figure(build(), os.path.join(outdir, stem))
    return paths


def figure_samples(paths, classes, estimators, band, margin_m: float) -> dict:
    """What Figs. 4 and 5 and the road PSD figure draw, read from the figure cell's artifacts.

    Parameters
    ----------
    paths : mapping
        Artifact paths by key: ``roads_<class>``, ``observed_<class>``, ``truth_<class>`` and
        ``examples_<class>_<estimator>`` (shard 0 of the figure cell, as the figures rule
        lists them).
    classes, estimators : sequence of str
        The road classes and estimators drawn.
    band : (float, float)
        The metric's band, cycles/m: the profiles are drawn band-limited to it.
    margin_m : float
        Left out at each end of a run, m.

    Returns
    -------
    dict
        The ``samples`` of :func:`write_figures`: ``roads`` (dx, every road of the shard),
        ``observed`` (time, sample 0's a1), ``profiles`` (distance, band-limited true and
        estimated road of sample 0, central window) and ``profiles_note``.
    """
    from .. import artifact_files
    from ..units import KMH

    band = tuple(band)
    out = {"observed": {}, "profiles": {}, "roads": {}}
    for road in classes:
        roads = artifact_files.read_artifact(
            paths[f"roads_{road}"], stage="roads", series=("road",)
        )
        out["roads"][road] = (roads.meta["dx_m"], roads.series("road"))
        obs = artifact_files.read_artifact(paths[f"observed_{road}"], series=("a1",), only=True)
        dt, a1 = obs.meta["dt"], _first(obs, "a1")
        out["observed"][road] = (np.arange(a1.size) * dt, a1)
        truth = artifact_files.read_artifact(
            paths[f"truth_{road}"], stage="truth", series=("road",), only=True
        )
        true, speed = _first(truth, "road"), truth.meta["speed_kmh"] * KMH
        x = np.arange(true.size) * speed * dt
        keep = (x >= margin_m) & (x <= x[-1] - margin_m)
        band_true = metrics.bandpass(true, dt, speed, band)  # what the metric compares
        for e in estimators:
            est = artifact_files.read_artifact(
                paths[f"examples_{road}_{e}"], stage="examples", series=("road",), only=True
            )
            band_est = metrics.bandpass(_first(est, "road"), dt, speed, band)
            out["profiles"][(road, e)] = (x[keep], band_true[keep], band_est[keep])
    out["profiles_note"] = (
        f"First sample of each road, band-limited to {band[0]:g}-{band[1]:g} cycles/m"
        " (the metric's band), central window"
    )
    return out


def _first(artifact, name: str) -> np.ndarray:
    """Sample 0 of an artifact's series ``name`` as float64 (the other rows are not converted)."""
    return np.asarray(artifact.series(name, dtype=np.float32)[0], dtype=float)
