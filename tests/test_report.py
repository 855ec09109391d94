"""Tests of roadest.report (tables, figures) and roadest.paper (the published values).

The errors tables are synthetic, with known per-cell arrays: every statistic is checked
against numpy on those arrays, and the paper's values against the paper's text.
"""

from __future__ import annotations

import math
import pathlib
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from roadest import iso8608, report
from roadest.report import paper

PAPER_TEXT = (
    pathlib.Path(__file__).resolve().parents[2] / "shared" / "paper" / "000_ec98258b11986b75.txt"
)

STUDIES = {
    "uncertainty": {
        "road_classes": ["A", "C", "E"],
        "parameters": ["m", "k", "c"],
        "variations_pct": [20, 40, 60],
        "speeds_kmh": [54],
        "snr_db": [float("inf")],
    },
    "speed": {
        "road_classes": ["A", "C", "E"],
        "parameters": ["mkc"],
        "variations_pct": [60],
        "speeds_kmh": [20, 50, 100],
        "snr_db": [float("inf")],
    },
    "noise": {
        "road_classes": ["A", "C", "E"],
        "parameters": ["mkc"],
        "variations_pct": [60],
        "speeds_kmh": [54],
        "snr_db": [0.9, 3.5, 9.5],
    },
}
ESTIMATORS = (("wiener", False), ("ica_oracle", True))
N = 12
POISON = 1e9  # the metric of flagged samples: any statistic that includes one is obviously wrong
NAN_CELL = (
    "C",
    "k",
    40.0,
    54.0,
    math.inf,
)  # one non-flagged sample of wiener here has a NaN metric


def _cells() -> list[tuple]:
    out = []
    for study in STUDIES.values():
        for cell in report.study_cells(study).itertuples(index=False):
            if tuple(cell) not in out:
                out.append(tuple(cell))
    return out


@pytest.fixture(scope="module")
def synthetic():
    """Errors with known arrays, and the expected non-flagged values of each (cell, estimator)."""
    rng = np.random.default_rng(7)
    rows, expected = [], {}
    for cell in _cells():
        for est, oracle in ESTIMATORS:
            values = rng.gamma(3.0, 2.0, N)
            iri = rng.normal(0.0, 8.0, N)
            hit = rng.uniform(size=N) < 0.7
            flag = (np.arange(N) % 5) == 2
            bounded = (np.arange(N) % 4) == 0
            metric = np.where(flag, POISON, values)
            excluded = flag.copy()
            if cell == NAN_CELL and est == "wiener":
                metric[0] = np.nan
                excluded[0] = True
            expected[(cell, est)] = {
                "values": values[~excluded],
                "iri": iri[~excluded],
                "hit": hit[~excluded],
                "flagged": int(excluded.sum()),
                "bounded": int(bounded.sum()),
            }
            for i in range(N):
                rows.append(
                    dict(
                        zip(report.CELL_KEYS, cell),
                        sensors="a1+a2+deflection",
                        estimator=est,
                        oracle=oracle,
                        sample=i,
                        shard=0,
                        relative_error=metric[i],
                        rms_error=2 * values[i],
                        gd_error=-values[i],
                        correlation=0.5,
                        flag=bool(flag[i]),
                        converged=True,
                        bounded=bool(bounded[i]),
                        iri_error=iri[i],
                        class_hit=bool(hit[i]),
                    )
                )
    return pd.DataFrame(rows), expected


@pytest.fixture(scope="module")
def tables(synthetic, tmp_path_factory):
    errors, _ = synthetic
    out = tmp_path_factory.mktemp("tables")
    return out, report.write_tables(errors, STUDIES, str(out), "relative_error", band=(0.05, 1.0))


def _read(out, name):
    return (out / f"{name}.csv").read_text()


def test_summarize_matches_numpy(synthetic):
    errors, expected = synthetic
    s = report.summarize(errors, "relative_error")
    assert len(s) == len(_cells()) * len(ESTIMATORS)
    for row in s.itertuples(index=False):
        cell = tuple(getattr(row, k) for k in report.CELL_KEYS)
        e = expected[(cell, row.estimator)]
        v = e["values"]
        assert row.n == N and row.flagged == e["flagged"] and row.bounded == e["bounded"]
        np.testing.assert_allclose(
            [row.min, row.mean, row.max, row.p5, row.median, row.p95],
            [v.min(), v.mean(), v.max(), np.percentile(v, 5), np.median(v), np.percentile(v, 95)],
            rtol=1e-12,
        )
        np.testing.assert_allclose(row.iri_error, np.mean(np.abs(e["iri"])), rtol=1e-12)
        np.testing.assert_allclose(row.class_hit, 100 * np.mean(e["hit"]), rtol=1e-12)
        assert row.max < POISON
    nan_row = s[
        (s["estimator"] == "wiener")
        & (s["road_class"] == "C")
        & (s["param"] == "k")
        & (s["var_pct"] == 40)
    ]
    assert (
        int(nan_row["flagged"].iloc[0]) == expected[(NAN_CELL, "wiener")]["flagged"] == 1 + N // 5
    )


def test_write_tables_paths_and_captions(tables):
    out, paths = tables
    assert paths == [
        str(out / f"table{i}.{ext}") for i in range(3, 9) for ext in ("csv", "md", "tex")
    ]
    for p in paths:
        assert pathlib.Path(p).stat().st_size > 0
    for i in range(3, 9):
        for ext in ("md", "tex"):
            text = (out / f"table{i}.{ext}").read_text()
            head = text.split("\n\n")[0].replace("\\_", "_").replace("\\%", "%")
            assert f"Table {i}." in head.split("Metric")[0]
            assert "Metric: relative_error" in head
            assert "band 0.05 to 1 cycles/m" in head
            assert "errors are in percent" in head
            assert "ica_oracle (oracle: uses the true road)" in head
            assert ("not a target" in head) == (i in (3, 7, 8))
            assert (
                "does not state its error metric"
                if i in (3, 7, 8)
                else "never states its error metric"
            ) in head
        md = (out / f"table{i}.md").read_text()
        assert "### Estimator: wiener" in md
        assert "### Estimator: ica_oracle (oracle: uses the true road)" in md
        assert "### Estimator: wiener (oracle" not in md


def test_table3_layout_values_and_paper(synthetic, tables):
    errors, expected = synthetic
    out, _ = tables
    t = pd.read_csv(out / "table3.csv", header=[0, 1, 2], index_col=[0, 1, 2, 3])
    assert t.index.names == ["estimator", "oracle", "road_class", "statistic"]
    assert t.shape == (len(ESTIMATORS) * 3 * len(report.GRID_STATS), 9 * 2)
    assert list(dict.fromkeys(t.index.get_level_values("estimator"))) == [
        "wiener",
        "ica_oracle (oracle: uses the true road)",
    ]
    # the oracle flag column follows the estimator
    oracle = {
        e: set(map(str, t.xs(e, level="estimator").index.get_level_values("oracle")))
        for e in t.index.get_level_values("estimator").unique()
    }
    assert oracle == {"wiener": {"False"}, "ica_oracle (oracle: uses the true road)": {"True"}}
    # paper's column order: 20 % (m, k, c), 40 % ..., each ours then paper
    assert [tuple(c) for c in t.columns[:4]] == [
        ("20.0", "m", "ours"),
        ("20.0", "m", "paper (ICA)"),
        ("20.0", "k", "ours"),
        ("20.0", "k", "paper (ICA)"),
    ]

    def cell(est, road, stat, var, p, src="ours"):
        label = report.estimator_label(est, est.endswith("_oracle"))
        rows = t[
            (t.index.get_level_values("estimator") == label)
            & (t.index.get_level_values("road_class") == road)
            & (t.index.get_level_values("statistic") == stat)
        ]
        return float(rows[(f"{var:.1f}", p, src)].iloc[0])

    for est, _o in ESTIMATORS:
        for road, var, p in (("A", 20, "m"), ("C", 40, "k"), ("E", 60, "c")):
            e = expected[((road, p, float(var), 54.0, math.inf), est)]
            assert cell(est, road, "Min", var, p) == pytest.approx(e["values"].min(), rel=1e-12)
            assert cell(est, road, "Average", var, p) == pytest.approx(
                e["values"].mean(), rel=1e-12
            )
            assert cell(est, road, "Max", var, p) == pytest.approx(e["values"].max(), rel=1e-12)
            assert cell(est, road, "flagged", var, p) == e["flagged"]
            assert cell(est, road, "bounded", var, p) == e["bounded"]
            assert cell(est, road, "n", var, p) == N
            assert cell(est, road, "IRI error", var, p) == pytest.approx(
                np.mean(np.abs(e["iri"])), rel=1e-12
            )
            assert cell(est, road, "class hit", var, p) == pytest.approx(
                100 * np.mean(e["hit"]), rel=1e-12
            )
    # the paper's values beside ours, as printed in its Table 3
    assert cell("wiener", "E", "Max", 60, "c", "paper (ICA)") == 5.71
    assert cell("ica_oracle", "A", "Average", 60, "m", "paper (ICA)") == 3.02
    assert cell("wiener", "A", "Min", 20, "m", "paper (ICA)") == 0.70
    assert cell("wiener", "C", "Average", 40, "k", "paper (ICA)") == 2.09
    assert math.isnan(cell("wiener", "C", "n", 40, "k", "paper (ICA)"))
    # and the caption notes the paper's own inconsistency (road A, 60 %: Average > Max)
    assert "Average exceeds its Max" in (out / "table3.md").read_text().split("\n")[0]


def test_tables_4_to_6_quantiles(synthetic, tables):
    errors, expected = synthetic
    out, _ = tables
    for number, p in ((4, "m"), (5, "k"), (6, "c")):
        t = pd.read_csv(out / f"table{number}.csv", index_col=[0, 1, 2, 3])
        assert list(t.columns) == list(report.QUANTILE_STATS)
        assert t.index.names == ["estimator", "oracle", "var_pct", "road_class"]
        assert len(t) == len(ESTIMATORS) * 3 * 3
        for (label, _o, var, road), row in t.iterrows():
            est = label.split(" ")[0]
            assert label == report.estimator_label(est, est.endswith("_oracle"))
            e = expected[((road, p, float(var), 54.0, math.inf), est)]
            np.testing.assert_allclose(
                [row["p5"], row["median"], row["p95"], row["mean"]],
                [
                    np.percentile(e["values"], 5),
                    np.median(e["values"]),
                    np.percentile(e["values"], 95),
                    e["values"].mean(),
                ],
                rtol=1e-12,
            )
            assert (row["n"], row["flagged"], row["bounded"]) == (N, e["flagged"], e["bounded"])


def test_tables_7_and_8(synthetic, tables):
    errors, expected = synthetic
    out, _ = tables
    for number, key, values, paper_spots in (
        (
            7,
            "speed_kmh",
            (20.0, 50.0, 100.0),
            {("E", "100.0", "Max"): 6.2, ("A", "20.0", "Min"): 1.5, ("C", "50.0", "Average"): 4.3},
        ),
        (
            8,
            "snr_db",
            (0.9, 3.5, 9.5),
            {("C", "3.5", "Max"): 6.60, ("E", "9.5", "Average"): 7.7, ("A", "0.9", "Min"): 3.8},
        ),
    ):
        t = pd.read_csv(out / f"table{number}.csv", header=[0, 1, 2], index_col=[0, 1, 2])
        assert t.index.names == ["estimator", "oracle", "statistic"]
        assert t.shape == (len(ESTIMATORS) * len(report.GRID_STATS), 3 * 3 * 2)
        for (road, v, stat), value in paper_spots.items():
            got = t.xs(stat, level="statistic")[(road, v, "paper (ICA)")]
            assert (got == value).all()
        for est, _o in ESTIMATORS:
            label = report.estimator_label(est, est.endswith("_oracle"))
            block = t.xs(label, level="estimator").droplevel("oracle")
            for road in "ACE":
                for v in values:
                    cell = [road, "mkc", 60.0, 54.0, math.inf]
                    cell[3 if key == "speed_kmh" else 4] = v
                    e = expected[(tuple(cell), est)]
                    col = (road, f"{v:.1f}", "ours")
                    assert block.loc["Max", col] == pytest.approx(e["values"].max(), rel=1e-12)
                    assert block.loc["Average", col] == pytest.approx(e["values"].mean(), rel=1e-12)
                    assert block.loc["flagged", col] == e["flagged"]


def test_headline_metric_is_used(synthetic, tmp_path):
    errors, expected = synthetic
    report.write_tables(errors, STUDIES, str(tmp_path), "rms_error")
    t = pd.read_csv(tmp_path / "table4.csv", index_col=[0, 1, 2, 3])
    e = expected[(("A", "m", 20.0, 54.0, math.inf), "wiener")]
    # rms_error = 2 x the known values on non-flagged rows; the flagged ones are still excluded
    assert t.loc[("wiener", False, 20, "A"), "mean"] == pytest.approx(
        2 * e["values"].mean(), rel=1e-12
    )
    assert "Metric: rms_error" in (tmp_path / "table4.md").read_text()


def test_bad_input(synthetic, tmp_path):
    errors, _ = synthetic
    with pytest.raises(ValueError, match="headline_metric"):
        report.write_tables(errors, STUDIES, str(tmp_path), "l1_error")
    with pytest.raises(ValueError, match="lacks column"):
        report.write_tables(errors.drop(columns=["bounded"]), STUDIES, str(tmp_path))
    missing = errors[
        ~(
            (errors["road_class"] == "E")
            & (errors["speed_kmh"] == 100)
            & (errors["estimator"] == "wiener")
        )
    ]
    with pytest.raises(ValueError, match="no rows for 1 .cell, estimator. pair"):
        report.write_tables(missing, STUDIES, str(tmp_path))
    with pytest.raises(ValueError, match="studies"):
        report.write_tables(errors, {"uncertainty": STUDIES["uncertainty"]}, str(tmp_path))
    with pytest.raises(ValueError, match="duplicate"):
        report.summarize(pd.concat([errors, errors.iloc[:1]]))
    mixed = errors.copy()
    mixed.loc[mixed.index[0], "oracle"] = True
    with pytest.raises(ValueError, match="both oracle values"):
        report.summarize(mixed)


def _paper_block(text: str, title: str) -> dict[str, list[float]]:
    """The Min / Average / Max rows after ``title`` in the paper's text, road sub-headings kept."""
    start = text.index(title)
    rows: dict[str, list[float]] = {}
    road = ""
    for line in text[start:].splitlines()[1:]:
        m = re.match(r"Road <i>([A-H])</i>", line)
        if m:
            road = m.group(1)
        cells = line.split("\t")
        if cells[0] in paper.STATISTICS:
            rows[road + cells[0]] = [float(c) for c in cells[1:] if c.strip()]
            if len(rows) == (9 if "Table 3." in title else 3):
                return rows
    raise AssertionError(f"could not read {title!r} from the paper's text")


@pytest.mark.skipif(
    not PAPER_TEXT.exists(),
    reason=f"needs an input outside the repository: the paper's text ({PAPER_TEXT.name}, "
    "not shipped: the repository cites the paper by title)",
)
def test_paper_transcription_against_text():
    text = PAPER_TEXT.read_text(encoding="utf-8")
    t3 = _paper_block(text, "Table 3. Maximum")
    got = paper.table3()
    for key, values in t3.items():
        road, stat = key[0], key[1:]
        sub = got[(got["road_class"] == road) & (got["statistic"] == stat)]
        assert sub["value"].tolist() == values
        assert sub["var_pct"].tolist() == [20.0] * 3 + [40.0] * 3 + [60.0] * 3
        assert sub["param"].tolist() == ["m", "k", "c"] * 3
    for name, func, key, levels in (
        ("Table 7. Speed", paper.table7, "speed_kmh", [20.0, 50.0, 100.0]),
        ("Table 8. Noise", paper.table8, "snr_db", [0.9, 3.5, 9.5]),
    ):
        block = _paper_block(text, name)
        got = func()
        for stat, values in block.items():
            sub = got[got["statistic"] == stat]
            assert sub["value"].tolist() == values
            assert sub[key].tolist() == levels * 3
            assert sub["road_class"].tolist() == ["A"] * 3 + ["C"] * 3 + ["E"] * 3


def test_paper_spot_values_and_inconsistencies():
    t3, t7, t8 = paper.table3(), paper.table7(), paper.table8()
    assert (len(t3), len(t7), len(t8)) == (81, 27, 27)

    def value(t, **keys):
        mask = np.ones(len(t), bool)
        for k, v in keys.items():
            mask &= (t[k] == v).to_numpy()
        (val,) = t.loc[mask, "value"]
        return val

    assert value(t3, road_class="E", param="c", var_pct=60.0, statistic="Max") == 5.71
    assert value(t3, road_class="A", param="m", var_pct=20.0, statistic="Average") == 0.94
    assert value(t7, road_class="E", speed_kmh=100.0, statistic="Max") == 6.2
    assert value(t8, road_class="C", snr_db=3.5, statistic="Max") == 6.60
    bad = paper.order_violations(t3)
    assert sorted(zip(bad["road_class"], bad["param"], bad["var_pct"])) == [
        ("A", "c", 60.0),
        ("A", "k", 60.0),
        ("A", "m", 60.0),
    ]
    assert (bad["Average"] > bad["Max"]).all()
    assert paper.order_violations(t7).empty and paper.order_violations(t8).empty
    assert any("Average row" in s and "road A" in s for s in paper.INCONSISTENCIES)


def test_running_statistics_matches_prefix_numpy():
    v = np.random.default_rng(3).gamma(2.0, 2.0, 40)
    r = report.running_statistics(v)
    for k in (1, 2, 7, 40):
        np.testing.assert_allclose(
            r.loc[k - 1, ["mean", "lower", "upper"]].to_numpy(dtype=float),
            [v[:k].mean(), np.percentile(v[:k], 5), np.percentile(v[:k], 95)],
            rtol=1e-12,
        )
    assert r["n"].tolist() == list(range(1, 41))


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(11)
    dx, length = 0.05, 40.0
    t = np.arange(2000) * 1e-3
    observed = {
        r: (t, (i + 1) * np.sin(2 * np.pi * 1.3 * t) + rng.normal(0, 0.1, t.size))
        for i, r in enumerate("ACE")
    }
    roads, profiles = {}, {}
    for r in "ACE":
        prof = iso8608.profile(r, length, dx, rng, n_profiles=3)
        roads[r] = (dx, prof)
        x = np.arange(prof.shape[1]) * dx
        for est in ("wiener", "ica_oracle"):
            profiles[(r, est)] = (x, prof[0], prof[0] + rng.normal(0, 1e-3, x.size))
    return {"observed": observed, "profiles": profiles, "roads": roads}


@pytest.mark.heavy
def test_write_figures(synthetic, samples, tmp_path):
    errors, _ = synthetic
    paths = report.write_figures(errors, samples, STUDIES, str(tmp_path))
    stems = [
        "fig4_observed",
        "fig5_profiles",
        "fig_road_psd",
        "fig_convergence",
        "fig_errors_uncertainty",
        "fig_errors_speed",
        "fig_errors_noise",
    ]
    assert paths == [str(tmp_path / f"{s}.{ext}") for s in stems for ext in ("png", "pdf")]
    for p in paths:
        head = pathlib.Path(p).read_bytes()[:8]
        assert head.startswith(b"\x89PNG") if p.endswith(".png") else head.startswith(b"%PDF")
        assert pathlib.Path(p).stat().st_size > 5000


@pytest.mark.heavy
def test_save_figure_writes_what_savefig_writes(samples, tmp_path, monkeypatch):
    """save_figure's one draw per format (laid out in that draw) against matplotlib's own
    Figure.savefig under the report's style, PNG then PDF, each on a new figure (a layout's
    last bits depend on the layouts before it): the same bytes, for a figure that
    constrained layout arranges (shared axes, a legend outside the axes, a title above)."""
    import matplotlib

    monkeypatch.setenv("SOURCE_DATE_EPOCH", "0")  # the PDF's creation date, else the clock
    one_road = {k: v for k, v in samples["profiles"].items() if k[0] == "A"}  # two panels
    paths = report.save_figure(report.fig_profiles(one_road, "a note"), str(tmp_path / "ours"))
    assert paths == [str(tmp_path / f"ours.{ext}") for ext in ("png", "pdf")]
    reference = report.fig_profiles(one_road, "a note")
    for ext in ("png", "pdf"):
        with matplotlib.rc_context(report.STYLE):
            reference.savefig(tmp_path / f"reference.{ext}", format=ext)
        ours, theirs = ((tmp_path / f"{s}.{ext}").read_bytes() for s in ("ours", "reference"))
        assert ours == theirs, ext


def test_figures_label_oracles_and_units(synthetic, samples):
    errors, _ = synthetic
    fig = report.fig_profiles(samples["profiles"])
    titles = [ax.get_title() for ax in fig.axes]
    assert sum(report.ORACLE_LABEL in s for s in titles) == 3  # one per road for ica_oracle
    assert all(report.ORACLE_LABEL not in s for s in titles if "wiener" in s)
    assert {ax.get_xlabel() for ax in fig.axes} >= {"Distance (m)"}
    assert {ax.get_ylabel() for ax in fig.axes} >= {"Elevation (mm)"}
    fig = report.fig_convergence(errors, STUDIES)
    assert len(fig.axes) == 3 * len(ESTIMATORS)
    assert sum(report.ORACLE_LABEL in ax.get_title() for ax in fig.axes) == 3
    # the running mean drawn ends at the mean of the non-flagged samples of that cell
    ax = fig.axes[0]
    cell = report.default_convergence_cells(STUDIES)[0]
    rows = errors[(errors["estimator"] == "wiener") & ~errors["flag"]]
    for k, v in cell.items():
        rows = rows[rows[k] == v]
    mean_line = ax.get_lines()[0]
    assert mean_line.get_ydata()[-1] == pytest.approx(rows["relative_error"].mean(), rel=1e-12)
    assert mean_line.get_xdata()[-1] == len(rows)
    fig = report.fig_road_psd(samples["roads"])
    ax = fig.axes[0]
    assert ax.get_xscale() == ax.get_yscale() == "log"
    assert "cycles/m" in ax.get_xlabel() and "m³" in ax.get_ylabel()
    fig = report.fig_observed(samples["observed"])
    assert [ax.get_ylabel() for ax in fig.axes] == ["a1 (m/s²)"] * 3 and fig.axes[
        -1
    ].get_xlabel() == "Time (s)"
    fig = report.fig_error_distribution(errors, STUDIES["uncertainty"], name="uncertainty")
    assert len(fig.axes) == 3 and all(ax.get_ylabel() == "relative_error (%)" for ax in fig.axes)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["wiener", "ica_oracle " + report.ORACLE_LABEL]
    # each box spans the quartiles (numpy) of its cell's non-flagged values, boxes ordered by
    # cell then estimator, in the panel of the cell's parameter
    _, expected = synthetic
    cells = report.study_cells(STUDIES["uncertainty"])
    for ax, param in zip(fig.axes, ("m", "k", "c")):
        boxes = list(ax.patches)
        want = [
            np.percentile(expected[(tuple(cell), est)]["values"], [25, 75])
            for cell in cells[cells["param"] == param].itertuples(index=False)
            for est, _ in ESTIMATORS
        ]
        assert len(boxes) == len(want) == 18
        for box, (q1, q3) in zip(boxes, want):
            y = box.get_path().vertices[:, 1]
            np.testing.assert_allclose([y.min(), y.max()], [q1, q3], rtol=1e-12)


# --------------------------------------------------------------------------- realism (Table 9)

REALISM = {
    "road_classes": ["C"],
    "parameters": ["mkc"],
    "variations_pct": [60],
    "speeds_kmh": [54],
    "snr_db": [9.5],  # the noise study's cell C, mkc, 60 %, 54 km/h, 9.5 dB
    "conditions": ["paper", "logger_100hz", "iso_w1.5", "events"],  # not sorted: config order
}
CONDITIONS = {
    "paper": {"description": "the paper's model"},
    "iso_w1.5": {"description": "ISO 8608 road, waviness w = 1.5", "road": {"waviness": 1.5}},
    "logger_100hz": {"description": "logger at 100 Hz", "recorder": {"rate_hz": 100}},
    "events": {"road": {"events": True}},  # no description: shown by name
}
REALISM_CELL = {
    "road_class": "C",
    "param": "mkc",
    "var_pct": 60.0,
    "speed_kmh": 54.0,
    "snr_db": 9.5,
}


@pytest.fixture(scope="module")
def realism(synthetic):
    """The synthetic errors with a ``condition`` column: every row of the paper's studies at
    "paper", and the realism cell again under each other condition with new values."""
    errors, _ = synthetic
    rng = np.random.default_rng(19)
    paper_rows = errors.assign(condition="paper")
    at_cell = np.ones(len(errors), bool)
    for k, v in REALISM_CELL.items():
        at_cell &= (errors[k] == v).to_numpy()
    base = errors[at_cell]
    others = []
    for j, cond in enumerate(REALISM["conditions"][1:]):
        rows = base.assign(condition=cond).copy()
        values = rng.gamma(3.0, 4.0 * (j + 2), len(rows))
        flag = rng.uniform(size=len(rows)) < 0.25
        rows["relative_error"] = np.where(flag, POISON, values)
        if cond == "iso_w1.5":  # a non-finite metric on a non-flagged sample: counted as flagged
            rows.iloc[1, rows.columns.get_loc("relative_error")] = np.inf
        rows["flag"] = flag
        rows["iri_error"] = rng.normal(0.0, 10.0, len(rows))
        rows["class_hit"] = rng.uniform(size=len(rows)) < 0.5
        others.append(rows)
    return pd.concat([paper_rows, *others], ignore_index=True)


@pytest.fixture(scope="module")
def tables9(realism, tmp_path_factory):
    out = tmp_path_factory.mktemp("tables9")
    studies = {**STUDIES, "realism": REALISM}
    paths = report.write_tables(
        realism, studies, str(out), "relative_error", (0.05, 1.0), conditions=CONDITIONS
    )
    return out, paths


def test_table9_numbers_against_pandas_groupby(realism, tables9):
    out, paths = tables9
    assert paths == [
        str(out / f"table{i}.{ext}") for i in range(3, 10) for ext in ("csv", "md", "tex")
    ]
    t = pd.read_csv(out / "table9.csv", index_col=[0, 1, 2])
    assert t.index.names == ["estimator", "oracle", "condition"]
    assert list(t.columns) == ["mean", "max", "n", "flagged", "IRI error", "class hit"]
    # the reference: plain pandas on the realism cell's rows
    cell = realism
    for k, v in REALISM_CELL.items():
        cell = cell[cell[k] == v]
    bad = cell["flag"] | ~np.isfinite(cell["relative_error"])
    ok = cell[~bad].assign(abs_iri=lambda d: d["iri_error"].abs())
    g = ok.groupby(["estimator", "condition"])
    ref = pd.DataFrame(
        {
            "mean": g["relative_error"].mean(),
            "max": g["relative_error"].max(),
            "IRI error": g["abs_iri"].mean(),
            "class hit": 100 * g["class_hit"].mean(),
        }
    )
    ref["n"] = cell.groupby(["estimator", "condition"]).size()
    ref["flagged"] = bad.groupby([cell["estimator"], cell["condition"]]).sum()
    assert (ref["max"] < POISON).all() and (ref["flagged"] > 0).any()
    rows = 0
    for (label, oracle, cond), row in t.iterrows():
        est = label.split(" ")[0]
        assert label == report.estimator_label(est, est.endswith("_oracle"))
        assert bool(oracle) == est.endswith("_oracle")
        r = ref.loc[(est, cond)]
        np.testing.assert_allclose(
            row[["mean", "max", "IRI error", "class hit"]].to_numpy(float),
            r[["mean", "max", "IRI error", "class hit"]].to_numpy(float),
            rtol=1e-12,
        )
        assert (row["n"], row["flagged"]) == (r["n"], r["flagged"]) == (N, r["flagged"])
        rows += 1
    assert rows == len(ESTIMATORS) * len(REALISM["conditions"])
    # one row per condition, in the config's order, within each estimator's block
    for est, oracle in ESTIMATORS:
        label = report.estimator_label(est, oracle)
        assert (
            list(t.xs(label, level="estimator").index.get_level_values("condition"))
            == (REALISM["conditions"])
        )
    assert list(dict.fromkeys(t.index.get_level_values("estimator"))) == [
        report.estimator_label(e, o) for e, o in ESTIMATORS
    ]
    # the non-finite metric of iso_w1.5 is counted as flagged, like a flag
    w15 = cell[(cell["condition"] == "iso_w1.5") & (cell["estimator"] == "wiener")]
    assert t.loc[("wiener", False, "iso_w1.5"), "flagged"] == int(w15["flag"].sum()) + 1


def test_table9_markdown_latex_and_caption(realism, tables9):
    out, _ = tables9
    t = pd.read_csv(out / "table9.csv", index_col=[0, 1, 2])
    md = (out / "table9.md").read_text()
    head = md.split("\n\n")[0]
    assert head.startswith("Table 9. Realism study")
    for part in (
        "Metric: relative_error",
        "band 0.05 to 1 cycles/m",
        "errors are in percent",
        "Cells: road class C; uncertain parameter mkc (m1, k1 and c1 together); "
        "variation (+-) 60%; speed 54 km/h; SNR 9.5 dB; sensors a1+a2+deflection.",
        "ica_oracle (oracle: uses the true road)",
        "Conditions, in the config's order: paper (the paper's model); logger_100hz (logger at "
        "100 Hz); iso_w1.5 (ISO 8608 road, waviness w = 1.5); events.",
    ):
        assert part in head, part
    assert "### Estimator: wiener\n" in md
    assert "### Estimator: ica_oracle (oracle: uses the true road)" in md
    # flagged as "k of n", the n column folded into it
    block = md.split("### Estimator: ica_oracle")[1]
    lines = [ln for ln in block.splitlines() if ln.startswith("| True")]
    assert [ln.split("|")[2].strip() for ln in lines] == REALISM["conditions"]
    for ln in lines:
        cond, flagged = ln.split("|")[2].strip(), ln.split("|")[5].strip()
        assert (
            flagged
            == f"{t.loc[('ica_oracle ' + report.ORACLE_LABEL, True, cond), 'flagged']} of {N}"
        )
    assert "| n " not in md
    tex = (out / "table9.tex").read_text()
    assert tex.startswith("% table9: generated by roadest.report.write_tables")
    assert r"\noindent\textbf{Table 9.} Realism study" in tex
    assert r"iso\_w1.5 (ISO 8608 road, waviness w = 1.5)" in tex
    assert tex.count(r"\begin{tabular}") == len(ESTIMATORS)


def test_condition_column_leaves_tables_3_to_8_unchanged(tables, tables9):
    """The realism rows share the noise study's cell (at other conditions): Tables 3 to 8 of a
    frame with them and a condition column are those of the frame without either."""
    out, _ = tables
    out9, _ = tables9
    for i in range(3, 9):
        for ext in ("csv", "md", "tex"):
            assert (out9 / f"table{i}.{ext}").read_bytes() == (out / f"table{i}.{ext}").read_bytes()


def test_study_selection_is_condition_aware(synthetic, realism, tmp_path):
    errors, _ = synthetic
    # a study's cells: the product of its lists, the conditions last and in config order
    cells = report.study_cells(REALISM, "realism")
    assert list(cells.columns) == [*report.CELL_KEYS, "condition"]
    assert cells["condition"].tolist() == REALISM["conditions"]
    assert "condition" not in report.study_cells(STUDIES["noise"]).columns
    assert report.study_conditions(STUDIES["noise"]) == ["paper"]
    # the noise study takes only the rows at "paper", though the realism rows share its cell
    noise = report.select_study(realism, STUDIES["noise"], "noise")
    assert set(noise["condition"]) == {"paper"}
    assert len(noise) == len(report.select_study(errors, STUDIES["noise"], "noise"))
    # a frame without a condition column is at "paper": the realism study at [paper] only works
    only_paper = {**REALISM, "conditions": ["paper"]}
    sel = report.select_study(errors, only_paper, "realism")
    assert set(sel["condition"]) == {"paper"} and len(sel) == N * len(ESTIMATORS)
    paths = report.write_tables(errors, {**STUDIES, "realism": only_paper}, str(tmp_path))
    assert paths[-3:] == [str(tmp_path / f"table9.{ext}") for ext in ("csv", "md", "tex")]
    t9 = pd.read_csv(tmp_path / "table9.csv", index_col=[0, 1, 2])
    assert t9.index.get_level_values("condition").tolist() == ["paper"] * len(ESTIMATORS)
    # ... and the other conditions have no rows in it
    with pytest.raises(ValueError, match="no rows for 6 .cell, estimator. pair.*logger_100hz"):
        report.select_study(errors, REALISM, "realism")
    # summarize groups by condition when the column is there
    s = report.summarize(report.select_study(realism, REALISM, "realism"))
    assert len(s) == len(ESTIMATORS) * len(REALISM["conditions"])
    # the same (cell, estimator, sample) under two conditions is not a duplicate
    report.summarize(realism)
    with pytest.raises(ValueError, match="duplicate"):
        report.summarize(pd.concat([realism, realism.iloc[:1]]))


def test_realism_bad_input(realism, tmp_path):
    studies = {**STUDIES, "realism": REALISM}
    with pytest.raises(ValueError, match=r"studies\['noise'\]\['conditions'\] must be \[paper\]"):
        report.write_tables(
            realism,
            {**studies, "noise": {**STUDIES["noise"], "conditions": ["iso_w1.5"]}},
            str(tmp_path),
        )


@pytest.mark.heavy
def test_realism_figure(realism, samples, tables9, tmp_path):
    out, _ = tables9
    studies = {**STUDIES, "realism": REALISM}
    paths = report.write_figures(realism, samples, studies, str(tmp_path), conditions=CONDITIONS)
    stems = [p.rsplit("/", 1)[1] for p in paths]
    assert stems[-4:] == [
        "fig_errors_realism.png",
        "fig_errors_realism.pdf",
        "fig_realism.png",
        "fig_realism.pdf",
    ]
    assert (tmp_path / "fig_realism.png").stat().st_size > 5000
    fig = report.fig_realism(realism, REALISM, conditions=CONDITIONS)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log" and ax.get_ylabel() == "relative_error (%)"
    assert [t.get_text() for t in ax.get_xticklabels()] == REALISM["conditions"]
    t = pd.read_csv(out / "table9.csv", index_col=[0, 1, 2])
    bars = {c.get_label(): c for c in ax.containers}
    markers = {ln.get_label(): ln for ln in ax.get_lines()}
    for est, oracle in ESTIMATORS:
        label = report.estimator_label(est, oracle)
        block = t.xs(label, level="estimator").droplevel("oracle")
        heights = [b.get_height() for b in bars[f"{label}: mean"]]
        np.testing.assert_allclose(heights, block["mean"].to_numpy(), rtol=1e-12)
        np.testing.assert_allclose(
            markers[f"{label}: max"].get_ydata(), block["max"].to_numpy(), rtol=1e-12
        )
        assert all(bool(b.get_hatch()) == oracle for b in bars[f"{label}: mean"])
    legend = [x.get_text() for x in ax.get_legend().get_texts()]
    assert legend == ["wiener", "ica_oracle " + report.ORACLE_LABEL, "max"]
    assert "iso_w1.5 (ISO 8608 road, waviness w = 1.5)" in fig._supxlabel.get_text().replace(
        "\n", " "
    )


def test_tables_path_does_not_import_matplotlib():
    code = (
        "import sys; from roadest import report; report.write_tables; report.summarize; "
        "assert 'matplotlib' not in sys.modules, 'matplotlib'; report.fig_realism; "
        "assert 'matplotlib' in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_roadest_paper_is_report_paper():
    from roadest import paper as alias

    assert alias.table3 is report.paper.table3 and alias.INCONSISTENCIES is paper.INCONSISTENCIES
    assert "Average exceeds its Max" in report.paper.comparison_note("table3")


def test_results_page_against_numpy(realism, tmp_path):
    """docs/results.md's tables (roadest.report.results), read back, against numpy on the
    synthetic samples: the pooled mean and max of each paper study, the flagged counts and
    the class-hit range, and Table 9's mean / max, |IRI error| and flagged per condition."""
    from roadest.report import results

    studies = {**STUDIES, "realism": REALISM}
    text = results.results_markdown(realism, studies, "relative_error", CONDITIONS)
    path = results.write_results(tmp_path / "results.md", text)
    got = results.read_results(path)
    assert set(got) == {
        results.PAPER_WORLD, results.REALISM_ERROR, results.REALISM_IRI, results.REALISM_FLAGGED
    }  # fmt: skip
    paper_rows = realism[realism["condition"] == "paper"]
    world = got[results.PAPER_WORLD]
    for est, oracle in ESTIMATORS:
        label = report.estimator_label(est, oracle)
        flagged = n = 0
        for name, study in STUDIES.items():
            cells = report.study_cells(study)
            rows = paper_rows[paper_rows["estimator"] == est].merge(
                cells, on=list(report.CELL_KEYS)
            )
            m = rows["relative_error"].to_numpy(float)
            ok = ~rows["flag"].to_numpy(bool) & np.isfinite(m)
            mean, mx = results.pair(world.loc[label, f"{name} mean / max"])
            assert mean == pytest.approx(m[ok].mean(), abs=0.05)
            assert mx == pytest.approx(m[ok].max(), abs=0.05)
            flagged, n = flagged + int((~ok).sum()), n + len(rows)
        assert world.loc[label, "flagged"] == f"{flagged} of {n}"
    cond_rows = realism.merge(
        report.study_cells(REALISM).drop(columns="condition").drop_duplicates()
    )
    for cond in REALISM["conditions"]:
        for est, oracle in ESTIMATORS:
            rows = cond_rows[(cond_rows["condition"] == cond) & (cond_rows["estimator"] == est)]
            m = rows["relative_error"].to_numpy(float)
            ok = ~rows["flag"].to_numpy(bool) & np.isfinite(m)
            label = report.estimator_label(est, oracle)
            mean, mx = results.pair(got[results.REALISM_ERROR].loc[label, cond])
            assert (mean, mx) == pytest.approx((m[ok].mean(), m[ok].max()), abs=0.05)
            iri = float(got[results.REALISM_IRI].loc[label, cond])
            assert iri == pytest.approx(
                np.abs(rows["iri_error"].to_numpy(float)[ok]).mean(), abs=0.05
            )
            assert got[results.REALISM_FLAGGED].loc[label, cond] == f"{(~ok).sum()} of {len(rows)}"
    for cond, spec in CONDITIONS.items():
        if cond in REALISM["conditions"] and spec.get("description"):
            assert f"- `{cond}`: {spec['description']}" in text
    assert "band-limited relative L2 error (%)" in text and "{" not in text
    with pytest.raises(ValueError, match="mean / max"):
        results.pair("12.5")
