"""The study's results page (docs/results.md): the headline statistics of a run, written
from the errors table by the report stage, and read back by the tests that pin them.

Each table of the page follows a marker line ``<!-- table: NAME -->``; :func:`read_results`
returns the tables by name, so a re-run of the study changes the numbers in one place.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from ..artifact_files import atomic_path
from .captions import condition_specs, estimator_label
from .summary import (
    CONDITION,
    METRIC_LABELS,
    REALISM,
    STUDIES,
    check_errors,
    extra_estimators,
    select_study,
    summarize,
)

MARKER = "<!-- table: {} -->"
"""The line before each generated table."""
PAPER_WORLD = "paper_world"
"""Per estimator over the paper's studies: mean / max per study, flagged, class hit per cell."""
REALISM_ERROR = "realism_error"
"""Table 9's headline metric per estimator and condition, ``mean / max``."""
REALISM_IRI = "realism_iri"
"""Table 9's mean |IRI error| (%) per estimator and condition."""
REALISM_FLAGGED = "realism_flagged"
"""Table 9's flagged samples per estimator and condition, ``k of n``."""
_PAIR = re.compile(r"^\s*(-?[\d.]+|nan) / (-?[\d.]+|nan)\s*$")


def _f(x: float) -> str:
    return f"{x:.1f}" if np.isfinite(x) else "nan"


def _span(lo: int, hi: int) -> str:
    return f"{lo}" if lo == hi else f"{lo} to {hi}"


def _markdown(df: pd.DataFrame, name: str) -> list[str]:
    """A marker line and a pipe table of strings (the index as the first column)."""
    cols = [df.index.name or "", *map(str, df.columns)]
    lines = [MARKER.format(name), "", "| " + " | ".join(cols) + " |"]
    lines.append("|" + "---|" * len(cols))
    for idx, row in df.iterrows():
        lines.append("| " + " | ".join([str(idx), *map(str, row)]) + " |")
    return [*lines, ""]


def _pooled(rows: pd.DataFrame, metric: str) -> pd.DataFrame:
    """Per estimator over all of a study's non-flagged samples: ``mean``, ``max``, and the
    counts ``flagged`` (as :func:`~roadest.report.summary.summarize`) and ``n``."""
    summ = summarize(rows.assign(_all="all"), metric, by=["_all"])
    summ["label"] = [estimator_label(e, o) for e, o in zip(summ["estimator"], summ["oracle"])]
    return summ.set_index("label")


def paper_world(errors: pd.DataFrame, studies: Mapping, metric: str) -> pd.DataFrame:
    """Per estimator over the paper's three studies (Tables 3 to 8): the headline metric's
    ``mean / max`` over each study's non-flagged samples, the flagged samples of all three,
    and the range of the class hit (%) over their cells."""
    others = extra_estimators(studies)
    out: dict[str, dict[str, str]] = {}
    flagged: dict[str, list[int]] = {}
    hits: dict[str, list[float]] = {}
    for name in STUDIES:
        rows = select_study(errors, studies[name], name, others)
        pooled = _pooled(rows, metric)
        cells = summarize(rows, metric)
        cells["label"] = [
            estimator_label(e, o) for e, o in zip(cells["estimator"], cells["oracle"])
        ]
        for label, p in pooled.iterrows():
            out.setdefault(label, {})[f"{name} mean / max"] = f"{_f(p['mean'])} / {_f(p['max'])}"
            f = flagged.setdefault(label, [0, 0])
            f[0] += int(p["flagged"])
            f[1] += int(p["n"])
            hits.setdefault(label, []).extend(cells.loc[cells["label"] == label, "class_hit"])
    for label in out:
        h = np.asarray(hits[label], float)
        lo, hi = np.nanmin(h), np.nanmax(h)
        out[label]["flagged"] = f"{flagged[label][0]} of {flagged[label][1]}"
        out[label]["class hit per cell, %"] = (
            f"{lo:.0f}" if round(lo) == round(hi) else f"{lo:.0f}-{hi:.0f}"
        )
    df = pd.DataFrame.from_dict(out, orient="index")
    df.index.name = "estimator"
    return df


def realism(errors: pd.DataFrame, studies: Mapping, metric: str) -> dict[str, pd.DataFrame]:
    """Table 9 by estimator (rows) and condition (columns, the config's order): the headline
    metric's ``mean / max``, the mean |IRI error| (%) and the flagged samples; ``-`` where an
    estimator does not run on a condition."""
    rows = select_study(errors, studies[REALISM], REALISM, ())
    summ = summarize(rows, metric)
    summ["label"] = [estimator_label(e, o) for e, o in zip(summ["estimator"], summ["oracle"])]
    conds = list(dict.fromkeys(studies[REALISM]["conditions"]))
    labels = list(dict.fromkeys(summ["label"]))
    tables = {}
    for name, cell in (
        (REALISM_ERROR, lambda r: f"{_f(r['mean'])} / {_f(r['max'])}"),
        (REALISM_IRI, lambda r: _f(r["iri_error"])),
        (REALISM_FLAGGED, lambda r: f"{int(r['flagged'])} of {int(r['n'])}"),
    ):
        df = pd.DataFrame("-", index=pd.Index(labels, name="estimator"), columns=conds)
        for _, r in summ.iterrows():
            df.loc[r["label"], r[CONDITION]] = cell(r)
        tables[name] = df
    return tables


def results_markdown(
    errors: pd.DataFrame,
    studies: Mapping,
    metric: str = "relative_error",
    conditions: Mapping | None = None,
) -> str:
    """docs/results.md of a run: its size, the paper's world (:func:`paper_world`) and, with a
    realism study, Table 9 (:func:`realism`) with every condition's description.

    Parameters
    ----------
    errors : pandas.DataFrame
        The errors table (:mod:`roadest.report`).
    studies : mapping
        ``config["studies"]``.
    metric : str
        The headline metric (percent).
    conditions : mapping, optional
        ``config["conditions"]``, for the conditions' descriptions.
    """
    check_errors(errors, metric)
    what, unit = METRIC_LABELS[metric]
    n_cells = errors.groupby([c for c in errors.columns if c in (
        "road_class", "param", "var_pct", "speed_kmh", "snr_db", CONDITION)]).ngroups  # fmt: skip
    per_cell = errors.groupby(["estimator", "road_class", "param", "var_pct", "speed_kmh", "snr_db",
                               *([CONDITION] if CONDITION in errors else [])])["sample"].nunique()  # fmt: skip
    lines = [
        "# Results of the study",
        "",
        "Generated by the report stage (`make report`, `roadest.report.results`) from",
        "`results/tables/errors.parquet` of the run; edit nothing here, re-run it. "
        f"{len(errors):,} rows: {n_cells} cells, {_span(per_cell.min(), per_cell.max())} samples per"
        f" cell and estimator. The statistic is the {what} ({unit}) over the non-flagged samples"
        " (a flagged sample: the estimator failed or did not converge); the full tables, with"
        " every cell, are `results/tables/table3.md` to `table9.md`.",
        "",
        "## The paper's world (Tables 3 to 8)",
        "",
        "ISO roads of waviness 2, the linear car of Table 1, an ideal recorder: the data the"
        " estimators' model describes. Mean and max over all samples of each study; the class"
        " hit is the share of samples whose estimated ISO 8608 class is the true one, its"
        " range over the cells.",
        "",
        *_markdown(paper_world(errors, studies, metric), PAPER_WORLD),
    ]
    if REALISM in studies:
        specs = condition_specs(conditions)
        tables = realism(errors, studies, metric)
        lines += [
            "## Beyond the paper's world (Table 9)",
            "",
            "One cell of the realism study under every condition, each one departure from the"
            " estimators' model. The conditions:",
            "",
        ]
        for c in tables[REALISM_ERROR].columns:
            desc = (specs.get(c) or {}).get("description")
            lines.append(f"- `{c}`" + (f": {desc}" if desc else ""))
        lines += ["", f"{what[0].upper()}{what[1:]}, mean / max ({unit}):", ""]
        lines += _markdown(tables[REALISM_ERROR], REALISM_ERROR)
        lines += ["Mean |IRI error| (%):", "", *_markdown(tables[REALISM_IRI], REALISM_IRI)]
        lines += ["Flagged samples:", "", *_markdown(tables[REALISM_FLAGGED], REALISM_FLAGGED)]
    return "\n".join(lines).rstrip() + "\n"


def write_results(path: str | Path, text: str) -> str:
    """Write the page (:func:`results_markdown`) atomically; returns the path."""
    with atomic_path(str(path)) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
    return str(path)


def read_results(path: str | Path) -> dict[str, pd.DataFrame]:
    """The generated tables of a results page, by name (strings, indexed by estimator)."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    tables = {}
    for i, line in enumerate(lines):
        m = re.fullmatch(r"<!-- table: (\w+) -->", line.strip())
        if not m:
            continue
        rows = []
        for row in lines[i + 2 :]:
            if not row.startswith("|"):
                break
            rows.append([c.strip() for c in row.strip().strip("|").split("|")])
        header, body = rows[0], rows[2:]
        df = pd.DataFrame([r[1:] for r in body], index=[r[0] for r in body], columns=header[1:])
        df.index.name = header[0]
        tables[m.group(1)] = df
    return tables


def pair(cell: str) -> tuple[float, float]:
    """The two numbers of a ``mean / max`` cell."""
    m = _PAIR.match(cell)
    if not m:
        raise ValueError(f"not a 'mean / max' cell: {cell!r}")
    return float(m.group(1)), float(m.group(2))
