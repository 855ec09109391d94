"""The study's tables (the paper's Tables 3 to 8, and Table 9 of the realism study).

Each table is written as CSV (numbers), Markdown and LaTeX (a caption, then one block per
estimator; oracle blocks are labelled :data:`~roadest.report.captions.ORACLE_LABEL`). Nothing
here imports matplotlib.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Mapping, Sequence

import pandas as pd

from ..artifact_files import atomic_path
from . import paper
from .captions import (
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
    PAPER_CONDITION,
    REALISM,
    STUDIES,
    check_errors,
    extra_estimators,
    select_study,
    study_cells,
    study_conditions,
    summarize,
)

GRID_STATS = ("Min", "Average", "Max", "n", "flagged", "bounded", "IRI error", "class hit")
"""Row labels of the grid tables (3, 7, 8): the paper's three, then counts, IRI and class."""
QUANTILE_STATS = (
    "p5",
    "median",
    "p95",
    "mean",
    "n",
    "flagged",
    "bounded",
    "IRI error",
    "class hit",
)
"""Columns of the per-parameter tables (4, 5, 6)."""
REALISM_STATS = ("mean", "max", "n", "flagged", "IRI error", "class hit")
"""Columns of Table 9 (realism study) in its CSV; Markdown and LaTeX show ``flagged`` as
"k of n" in place of the two count columns."""

_SUMMARY_OF = {
    "Min": "min",
    "Average": "mean",
    "Max": "max",
    "p5": "p5",
    "median": "median",
    "p95": "p95",
    "mean": "mean",
    "max": "max",
    "n": "n",
    "flagged": "flagged",
    "bounded": "bounded",
    "IRI error": "iri_error",
    "class hit": "class_hit",
}
_TABLE9_COUNTS_NOTE = (
    "Flagged samples (estimator failed or did not converge, or a non-finite metric) are excluded "
    "from every statistic and counted ('flagged': k of the condition's n samples); 'mean' and "
    "'max' are the headline metric's mean and maximum, 'IRI error' the mean |IRI error| (%) and "
    "'class hit' the share (%) of samples whose estimated ISO 8608 class is the true one, over "
    "the non-flagged samples."
)


def _order(values: Sequence) -> list:
    """Distinct values in first-seen order (the config's order)."""
    return list(dict.fromkeys(values))


def grid_table(
    summary: pd.DataFrame,
    cells: pd.DataFrame,
    col_keys: Sequence[str],
    published: pd.DataFrame | None = None,
    conditions: Mapping | None = None,
) -> pd.DataFrame:
    """A table in the paper's layout: rows (estimator, other keys, statistic), columns ``col_keys``.

    Parameters
    ----------
    summary : pandas.DataFrame
        Output of :func:`summarize` for the study's cells.
    cells : pandas.DataFrame
        The study's cells (:func:`study_cells`), which fix the order of rows and columns.
    col_keys : sequence of str
        Cell keys spanning the columns (e.g. ``("var_pct", "param")``).
    published : pandas.DataFrame, optional
        A tidy table of :mod:`roadest.report.paper`; its values go in a ``paper`` column beside
        ours for the cells that match ``conditions``.
    conditions : mapping, optional
        Cell key -> value the paper's table was computed at.

    Returns
    -------
    pandas.DataFrame
        Index ``(estimator, oracle, *row keys, statistic)`` with the statistics
        :data:`GRID_STATS`; columns ``(*col_keys, source)``, source ``ours`` (and ``paper
        (ICA)`` with ``published``). The row keys are ``road_class`` if it is not a column key,
        then every other cell key that takes more than one value in the study.
    """
    row_keys = [
        k for k in CELL_KEYS if k not in col_keys and (k == "road_class" or cells[k].nunique() > 1)
    ]
    long = summary.melt(
        id_vars=["estimator", "oracle", *CELL_KEYS],
        value_vars=list(dict.fromkeys(_SUMMARY_OF[s] for s in GRID_STATS)),
        var_name="_col",
        value_name="ours",
    )
    inverse = {}
    for stat in GRID_STATS:
        inverse.setdefault(_SUMMARY_OF[stat], stat)
    long["statistic"] = long["_col"].map(inverse)
    sources = ["ours"]
    if published is not None:
        match = cells
        for key, value in (conditions or {}).items():
            match = match[match[key] == value]
        pkeys = [c for c in published.columns if c not in ("statistic", "value")]
        pub = match.merge(published, on=pkeys, how="inner").rename(columns={"value": "paper (ICA)"})
        long = long.merge(pub, on=[*CELL_KEYS, "statistic"], how="left")
        sources.append("paper (ICA)")
    long["estimator"] = [estimator_label(e, o) for e, o in zip(long["estimator"], long["oracle"])]
    index_names = ["estimator", "oracle", *row_keys, "statistic"]
    wide = long.pivot_table(
        index=index_names, columns=list(col_keys), values=sources, aggfunc="first", dropna=False
    )
    wide = wide.reorder_levels([*range(1, len(col_keys) + 1), 0], axis=1)
    # Order rows and columns as in the config and the paper.
    est_order = list(dict.fromkeys(long["estimator"]))
    oracle_of = dict(zip(long["estimator"], long["oracle"]))
    row_values = [_order(cells[k]) for k in row_keys]
    rows = [
        (e, bool(oracle_of[e]), *r, s)
        for e in est_order
        for r in itertools.product(*row_values)
        for s in GRID_STATS
    ]
    col_values = [_order(cells[k]) for k in col_keys]
    cols = [(*c, s) for c in itertools.product(*col_values) for s in sources]
    wide = wide.reindex(
        index=pd.MultiIndex.from_tuples(rows, names=index_names),
        columns=pd.MultiIndex.from_tuples(cols, names=[*col_keys, "source"]),
    )
    return wide


def quantile_table(
    summary: pd.DataFrame, cells: pd.DataFrame, row_keys: Sequence[str] = ("var_pct", "road_class")
) -> pd.DataFrame:
    """Per-cell quantiles: rows (estimator, oracle, *row keys, varying keys), columns :data:`QUANTILE_STATS`.

    Returns
    -------
    pandas.DataFrame
        ``p5``, ``median``, ``p95``, ``mean`` of the headline metric over the non-flagged samples,
        the counts ``n``, ``flagged``, ``bounded``, and ``IRI error``, ``class hit`` (percent).
    """
    keys = list(row_keys) + [k for k in CELL_KEYS if k not in row_keys and cells[k].nunique() > 1]
    df = summary.copy()
    df["estimator"] = [estimator_label(e, o) for e, o in zip(df["estimator"], df["oracle"])]
    df = df.rename(columns={v: k for k, v in _SUMMARY_OF.items() if k in QUANTILE_STATS and k != v})
    est_order = list(dict.fromkeys(df["estimator"]))
    oracle_of = dict(zip(df["estimator"], df["oracle"]))
    out = df.set_index(["estimator", "oracle", *keys])[list(QUANTILE_STATS)]
    rows = [
        (e, bool(oracle_of[e]), *r)
        for e in est_order
        for r in itertools.product(*[_order(cells[k]) for k in keys])
    ]
    return out.reindex(pd.MultiIndex.from_tuples(rows, names=["estimator", "oracle", *keys]))


def realism_table(summary: pd.DataFrame, cells: pd.DataFrame) -> pd.DataFrame:
    """Table 9: one row per estimator and realism condition, columns :data:`REALISM_STATS`.

    Parameters
    ----------
    summary : pandas.DataFrame
        Output of :func:`summarize` for the realism study's rows (with ``condition``).
    cells : pandas.DataFrame
        The realism study's cells (:func:`study_cells`), which fix the order of the
        conditions (the config's).

    Returns
    -------
    pandas.DataFrame
        Index ``(estimator, oracle, condition, *varying keys)`` (the cell keys that take more
        than one value; none in the usual one-cell study), estimators in first-seen order and
        oracles labelled; columns ``mean``, ``max`` (headline metric over the non-flagged
        samples), ``n``, ``flagged``, ``IRI error`` (mean |IRI error|, %) and ``class hit``
        (%).
    """
    if CONDITION not in cells.columns:
        cells = cells.assign(**{CONDITION: PAPER_CONDITION})
    keys = [CONDITION] + [k for k in CELL_KEYS if cells[k].nunique() > 1]
    df = summary.copy()
    if CONDITION not in df.columns:
        df[CONDITION] = PAPER_CONDITION
    df["estimator"] = [estimator_label(e, o) for e, o in zip(df["estimator"], df["oracle"])]
    df = df.rename(columns={v: k for k, v in _SUMMARY_OF.items() if k in REALISM_STATS and k != v})
    est_order = list(dict.fromkeys(df["estimator"]))
    oracle_of = dict(zip(df["estimator"], df["oracle"]))
    out = df.set_index(["estimator", "oracle", *keys])[list(REALISM_STATS)]
    rows = [
        (e, bool(oracle_of[e]), *r)
        for e in est_order
        for r in itertools.product(*[_order(cells[k]) for k in keys])
    ]
    return out.reindex(pd.MultiIndex.from_tuples(rows, names=["estimator", "oracle", *keys]))


def _fmt_value(stat: str, value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if stat in ("n", "flagged", "bounded"):
        return f"{int(value)}"
    return f"{float(value):.2f}"


def _display(table: pd.DataFrame, stat_axis: str) -> pd.DataFrame:
    """String version of a table with flat column labels and readable key values."""
    disp = table.copy()
    if stat_axis == "index":
        stats = disp.index.get_level_values("statistic")
        disp = pd.DataFrame(
            [[_fmt_value(s, v) for v in row] for s, row in zip(stats, disp.to_numpy(dtype=object))],
            index=disp.index,
            columns=disp.columns,
        )
    else:
        disp = disp.astype(object)
        for c in disp.columns:
            disp[c] = [_fmt_value(c, v) for v in table[c]]
    if isinstance(disp.columns, pd.MultiIndex):
        names = disp.columns.names
        disp.columns = [
            " ".join(
                format_key(n, v) if n != "source" else ("" if v == "ours" else "paper ICA")
                for n, v in zip(names, c)
            ).strip()
            for c in disp.columns
        ]
    disp = disp.reset_index()
    for key in CELL_KEYS:
        if key in disp.columns:
            disp[key] = [format_key(key, v) for v in disp[key]]
    return disp


def _realism_display(table: pd.DataFrame) -> pd.DataFrame:
    """Table 9 as strings: the counts ``n`` and ``flagged`` shown as one column "k of n"."""
    disp = _display(table, "columns")
    disp["flagged"] = [
        f"{f} of {n}" if n else "" for f, n in zip(disp["flagged"], disp["n"], strict=True)
    ]
    return disp.drop(columns=["n"])


def _latex_escape(text: str) -> str:
    for a, b in (
        ("\\", r"\textbackslash{}"),
        ("&", r"\&"),
        ("%", r"\%"),
        ("_", r"\_"),
        ("#", r"\#"),
        ("$", r"\$"),
    ):
        text = text.replace(a, b)
    return text


def _write_table(
    table: pd.DataFrame,
    stem: str,
    cap: str,
    stat_axis: str,
    disp: pd.DataFrame | None = None,
) -> list[str]:
    """Write ``stem``.csv (numbers), .md and .tex (captioned, one block per estimator).

    ``disp`` is the string table shown in .md and .tex (default :func:`_display` of ``table``).
    """
    os.makedirs(os.path.dirname(stem) or ".", exist_ok=True)
    paths = [f"{stem}.csv", f"{stem}.md", f"{stem}.tex"]
    with atomic_path(paths[0]) as tmp:
        table.to_csv(tmp)
    if disp is None:
        disp = _display(table, stat_axis)
    blocks = list(dict.fromkeys(disp["estimator"])) if len(disp) else []
    md = [cap, ""]
    tex = [
        f"% {os.path.basename(stem)}: generated by roadest.report.write_tables; needs booktabs and graphicx",
        r"\noindent\textbf{"
        + _latex_escape(cap.split(".")[0])
        + ".} "
        + _latex_escape(cap.split(".", 1)[1].strip())
        + r"\par",
        "",
    ]
    if not blocks:
        md.append("_No cells of this kind in the study._")
        tex.append(r"\emph{No cells of this kind in the study.}")
    for block in blocks:
        part = disp[disp["estimator"] == block].drop(columns=["estimator"])
        title = f"Estimator: {block}"
        md += [f"### {title}", "", part.to_markdown(index=False, disable_numparse=True), ""]
        latex = part.to_latex(index=False, escape=True, caption=_latex_escape(title))
        if part.shape[1] > 10:  # wide: scale to the text width (needs graphicx)
            latex = latex.replace(
                "\\begin{tabular}", "\\resizebox{\\textwidth}{!}{%\n\\begin{tabular}", 1
            )
            latex = latex.replace("\\end{tabular}", "\\end{tabular}}", 1)
        tex.append(latex)
    for path, lines in ((paths[1], md), (paths[2], tex)):
        with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
            fh.write("\n".join(lines).rstrip() + "\n")
    return paths


def _check_paper_study(studies: Mapping, name: str) -> None:
    conds = study_conditions(studies[name], name)
    if conds != [PAPER_CONDITION]:
        raise ValueError(
            f"studies[{name!r}]['conditions'] must be [{PAPER_CONDITION}] or absent (Tables 3 to 8 "
            f"are the paper's study, beside the paper's values; vary the condition in the "
            f"{REALISM!r} study), got {conds!r}"
        )


def realism_caption(
    summary: pd.DataFrame,
    cells: pd.DataFrame,
    metric: str,
    band: tuple[float, float],
    conditions: Mapping | None = None,
    sensors: str | None = None,
) -> str:
    """Table 9's caption: the cell, the metric, the oracles, the counts and every condition.

    Parameters
    ----------
    summary, cells : pandas.DataFrame
        The realism study's :func:`summarize` output and cells.
    metric : str
        Headline metric.
    band : (float, float)
        Band of the metric, cycles/m.
    conditions : mapping, optional
        ``config["conditions"]``; a condition is described as ``name (description)``, by its
        name alone when it has no description.
    sensors : str, optional
        The sensor set of the errors table.
    """
    names = _order(cells[CONDITION]) if CONDITION in cells.columns else [PAPER_CONDITION]
    varying = [k for k in CELL_KEYS if cells[k].nunique() > 1]
    described = "; ".join(condition_label(c, conditions) for c in names)
    note = (
        f"Conditions, in the config's order: {described}. Each is a way in which the simulated "
        "road, vehicle or recorder departs from the model the estimators assume "
        f"('{PAPER_CONDITION}' is the paper's own model, as in Tables 3 to 8). The paper has no "
        "such study, so no published value stands beside ours."
    )
    return caption(
        "Table 9. Realism study: mean and maximum error of each estimator when the data come "
        "from conditions its model does not include, one row per condition",
        metric,
        band,
        summary,
        cells,
        varying,
        note,
        sensors,
        _TABLE9_COUNTS_NOTE,
    )


def write_tables(
    errors: pd.DataFrame,
    studies: Mapping,
    outdir: str,
    headline_metric: str = "relative_error",
    band: tuple[float, float] | None = None,
    conditions: Mapping | None = None,
) -> list[str]:
    """Write Tables 3 to 8 (and 9 with a realism study) as CSV, Markdown and LaTeX into ``outdir``.

    Parameters
    ----------
    errors : pandas.DataFrame
        The errors table (see :mod:`roadest.report`); its optional ``condition`` column names
        each row's realism condition (``"paper"`` for every row without it).
    studies : mapping
        ``config["studies"]`` with the keys ``uncertainty``, ``speed`` and ``noise``, and
        optionally ``realism`` (whose ``conditions`` list names the conditions of Table 9).
    outdir : str
        Directory of the tables (created if needed).
    headline_metric : str
        Metric column reported (one of ``roadest.metrics.NAMES``).
    band : (float, float), optional
        Band of the metrics, cycles/m, for the captions (default:
        ``errors.attrs["band_cycles_per_m"]`` if set, else ``roadest.metrics.DEFAULT_BAND``).
    conditions : mapping, optional
        ``config["conditions"]``: condition name -> settings with an optional ``description``,
        which Table 9's caption gives (a condition without one is shown by name).

    Returns
    -------
    list of str
        The paths written: ``table3.csv, table3.md, table3.tex, ..., table8.tex``, then
        ``table9.csv, table9.md, table9.tex`` if ``studies`` has ``realism``.

    Notes
    -----
    Table 3: rows road class x (Min, Average, Max, counts, IRI, class), columns variation x
    parameter, the paper's values beside ours. Tables 4, 5, 6: quantiles per cell for m, k, c.
    Table 7: speed study, columns road class x speed. Table 8: noise study, columns road class
    x SNR. Table 9: realism study, rows the conditions (in the config's order), columns the
    mean and max error, flagged count, IRI error and class hit. Tables 3 to 8 use the rows at
    condition ``"paper"`` only. One block per estimator; oracle blocks are labelled
    :data:`~roadest.report.captions.ORACLE_LABEL`.
    """
    check_errors(errors, headline_metric)
    if not isinstance(studies, Mapping) or any(s not in studies for s in STUDIES):
        raise ValueError(f"studies must be config['studies'] with keys {', '.join(STUDIES)}")
    for name in STUDIES:
        _check_paper_study(studies, name)
    conditions = condition_specs(conditions)
    if band is None:
        from .. import metrics  # only here: the tables job passes its band

        band = tuple(errors.attrs.get("band_cycles_per_m", metrics.DEFAULT_BAND))
    band = (float(band[0]), float(band[1]))
    sensors = (
        str(errors["sensors"].iloc[0]) if "sensors" in errors.columns and len(errors) else None
    )
    paths = _uncertainty_tables(errors, studies, outdir, headline_metric, band, sensors)
    paths += _grid_tables(errors, studies, outdir, headline_metric, band, sensors)
    if REALISM in studies:
        summ, cells = _summary_of(errors, studies, REALISM, headline_metric)
        t9 = realism_table(summ, cells)
        paths += _write_table(
            t9,
            os.path.join(outdir, "table9"),
            realism_caption(summ, cells, headline_metric, band, conditions, sensors),
            "columns",
            _realism_display(t9),
        )
    return paths


def _summary_of(
    errors: pd.DataFrame, studies: Mapping, name: str, metric: str
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """A study's per-cell statistics and its cells."""
    cells = study_cells(studies[name], name)
    rows = select_study(errors, studies[name], name, extra_estimators(studies))
    return summarize(rows, metric), cells


def _paper_caption(title, summ, cells, skip, paper_name, metric, band, sensors) -> str:
    """A caption of Tables 3 to 8, with the comparison note of the paper's table (or the
    note that the paper prints it empty)."""
    note = (
        paper.comparison_note(paper_name)
        if paper_name
        else (
            "The paper prints this table empty and never states its error metric, so no published "
            "value stands beside ours."
        )
    )
    return caption(title, metric, band, summ, cells, skip, note, sensors)


def _uncertainty_tables(errors, studies, outdir, metric, band, sensors) -> list[str]:
    """Table 3 (the grid of the uncertainty study) and Tables 4, 5, 6 (its quantiles for m,
    k and c)."""
    summ, cells = _summary_of(errors, studies, "uncertainty", metric)
    t3 = grid_table(summ, cells, ("var_pct", "param"), paper.table3(), paper.CONDITIONS["table3"])
    paths = _write_table(
        t3,
        os.path.join(outdir, "table3"),
        _paper_caption(
            "Table 3. Minimum, average and maximum error between the true and the estimated road profile "
            "for mass, stiffness and damping uncertainty, per road class (uncertainty study)",
            summ,
            cells,
            ("road_class", "param", "var_pct"),
            "table3",
            metric,
            band,
            sensors,
        ),
        "index",
    )
    for number, p in ((4, "m"), (5, "k"), (6, "c")):
        sub_s, sub_c = summ[summ["param"] == p], cells[cells["param"] == p]
        t = (
            quantile_table(sub_s, sub_c)
            if len(sub_c)
            else pd.DataFrame(columns=list(QUANTILE_STATS))
        )
        paths += _write_table(
            t,
            os.path.join(outdir, f"table{number}"),
            _paper_caption(
                f"Table {number}. Impact of the {PARAM_LABELS[p]} variation: percentiles (5, 50, 95), "
                "mean and counts of the error per variation and road class (uncertainty study); "
                "the paper prints this table empty; the figure fig_errors_uncertainty shows these "
                "distributions",
                sub_s,
                sub_c if len(sub_c) else cells,
                ("road_class", "var_pct"),
                None,
                metric,
                band,
                sensors,
            ),
            "columns",
        )
    return paths


def _grid_tables(errors, studies, outdir, metric, band, sensors) -> list[str]:
    """Tables 7 (speed study) and 8 (noise study), beside the paper's values."""
    paths: list[str] = []
    for number, name, key in ((7, "speed", "speed_kmh"), (8, "noise", "snr_db")):
        summ, cells = _summary_of(errors, studies, name, metric)
        t = grid_table(
            summ,
            cells,
            ("road_class", key),
            paper.TABLES[f"table{number}"](),
            paper.CONDITIONS[f"table{number}"],
        )
        what = (
            "vehicle speed"
            if name == "speed"
            else "sensor noise (SNR of the observed signal; the paper's 'wind variation [db]')"
        )
        paths += _write_table(
            t,
            os.path.join(outdir, f"table{number}"),
            _paper_caption(
                f"Table {number}. Impact of the {what}: minimum, average and maximum error per road class "
                f"({name} study)",
                summ,
                cells,
                ("road_class", key),
                f"table{number}",
                metric,
                band,
                sensors,
            ),
            "index",
        )
    return paths
