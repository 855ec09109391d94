"""Tests of roadest.artifact_files: Parquet artifacts written atomically and checked when read back."""

import math
import os

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from roadest import artifact_files


def _frame(n=4):
    return pd.DataFrame(
        {"sample": np.arange(n, dtype=np.int64), "shard": np.zeros(n, dtype=np.int64)}
    )


def _write(path, n=4, length=100, meta=None):
    rng = np.random.default_rng(0)
    road = rng.standard_normal((n, length)) * 1e-3
    artifact_files.write_artifact(
        _frame(n),
        str(path),
        {"stage": "roads", "dx_m": 0.05, "snr_db": math.inf, **(meta or {})},
        series={"road": road},
    )
    return road


def test_round_trip_keeps_values_types_and_metadata(tmp_path):
    path = tmp_path / "a.parquet"
    road = _write(path)
    art = artifact_files.read_artifact(
        str(path), 4, {"dx_m": 0.05, "snr_db": math.inf}, stage="roads", series=("road",)
    )
    np.testing.assert_array_equal(art.series("road"), road.astype(np.float32).astype(np.float64))
    assert art.table.schema.field("road").type == pa.list_(pa.float32())
    pd.testing.assert_frame_equal(art.frame(), _frame())
    assert art.meta["dx_m"] == 0.05 and art.meta["snr_db"] == math.inf and art.meta["rows"] == 4
    # The metadata is plain Parquet key-value metadata, readable without roadest.
    raw = pq.read_schema(path).metadata
    assert raw[b"roadest.stage"] == b'"roads"'


def test_pandas_strings_are_stored_as_plain_strings(tmp_path):
    df = pd.DataFrame({"road_class": pd.array(["A", "C"], dtype="string"), "x": [1.0, 2.0]})
    artifact_files.write_artifact(df, str(tmp_path / "s.parquet"), {"stage": "other"})
    assert pq.read_schema(tmp_path / "s.parquet").field("road_class").type == pa.string()


def test_failed_write_leaves_no_file(tmp_path):
    path = tmp_path / "b.parquet"
    with pytest.raises(ValueError, match="rows"):
        artifact_files.write_artifact(
            _frame(4), str(path), {"stage": "roads"}, series={"road": np.zeros((3, 10))}
        )
    assert os.listdir(tmp_path) == []


def test_write_replaces_atomically(tmp_path, monkeypatch):
    path = tmp_path / "c.parquet"
    _write(path, n=4)
    calls = []
    real = os.replace

    def spy(src, dst):
        calls.append((os.path.dirname(src), os.path.basename(src), dst))
        return real(src, dst)

    monkeypatch.setattr(artifact_files.os, "replace", spy)
    _write(path, n=2)
    ((tmp_dir, tmp_name, dst),) = calls
    assert tmp_dir == str(tmp_path) and tmp_name.startswith(".c.parquet.") and dst == str(path)
    assert artifact_files.read_artifact(str(path)).n_rows == 2
    assert os.listdir(tmp_path) == ["c.parquet"]


def test_truncated_file_names_the_file(tmp_path):
    path = tmp_path / "t.parquet"
    _write(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"t\.parquet: not a readable Parquet file"):
        artifact_files.read_artifact(str(path))


def test_foreign_parquet_is_rejected(tmp_path):
    path = tmp_path / "f.parquet"
    pq.write_table(pa.table({"sample": [0, 1]}), path)
    with pytest.raises(ValueError, match=r"f\.parquet: not a roadest artifact"):
        artifact_files.read_artifact(str(path))
    (tmp_path / "x.parquet").write_text("hello")
    with pytest.raises(ValueError, match=r"x\.parquet: not a readable Parquet file"):
        artifact_files.read_artifact(str(tmp_path / "x.parquet"))


def test_wrong_rows_stage_meta_and_series_are_named(tmp_path):
    path = tmp_path / "r.parquet"
    _write(path)
    with pytest.raises(ValueError, match="holds 4 rows, expected 5"):
        artifact_files.read_artifact(str(path), expect_rows=5)
    with pytest.raises(ValueError, match="expected a 'noisy' artifact"):
        artifact_files.read_artifact(str(path), stage="noisy")
    with pytest.raises(ValueError, match="metadata 'dx_m' is 0.05, expected 0.1"):
        artifact_files.read_artifact(str(path), expect_meta={"dx_m": 0.1})
    with pytest.raises(ValueError, match="lacks 'dt'"):
        artifact_files.read_artifact(str(path), expect_meta={"dt": 0.001})
    with pytest.raises(ValueError, match="missing series column 'a1'"):
        artifact_files.read_artifact(str(path), series=("a1",))


def test_schema_of_a_stage_is_checked(tmp_path):
    path = tmp_path / "e.parquet"
    artifact_files.write_artifact(_frame(2), str(path), {"stage": "errors"})
    with pytest.raises(ValueError, match="missing column 'road_class' of a 'errors' artifact"):
        artifact_files.read_artifact(str(path))
    df = _frame(2).assign(m1=[1, 2], k1=1.0, c1=1.0, bounded=False)  # m1 as integers
    artifact_files.write_artifact(df, str(path), {"stage": "responses"})
    with pytest.raises(ValueError, match="column 'm1' has type int64, expected double"):
        artifact_files.read_artifact(str(path))


def test_ragged_series_are_rejected(tmp_path):
    path = tmp_path / "g.parquet"
    table = pa.table(
        {
            "sample": pa.array([0, 1], pa.int64()),
            "shard": pa.array([0, 0], pa.int64()),
            "road": pa.array([[0.0, 1.0], [0.0]], pa.list_(pa.float32())),
        }
    )
    artifact_files.write_artifact(table, str(path), {"stage": "roads"})
    with pytest.raises(ValueError, match="series of different lengths"):
        artifact_files.read_artifact(str(path), series=("road",))


def test_metadata_row_count_guards_against_rewritten_files(tmp_path):
    path = tmp_path / "h.parquet"
    _write(path, n=4)
    table = pq.read_table(path)
    pq.write_table(table.slice(0, 3).replace_schema_metadata(table.schema.metadata), path)
    with pytest.raises(ValueError, match="holds 3 rows, its metadata says 4"):
        artifact_files.read_artifact(str(path))


def test_only_reads_the_requested_series(tmp_path):
    path = tmp_path / "o.parquet"
    rng = np.random.default_rng(1)
    a1, road = rng.standard_normal((3, 20)), rng.standard_normal((3, 20))
    df = _frame(3).assign(m1=1.0, k1=2.0, c1=3.0, bounded=False, extra=7.0)
    artifact_files.write_artifact(
        df, str(path), {"stage": "responses"}, series={"road": road, "a1": a1}
    )
    art = artifact_files.read_artifact(str(path), 3, stage="responses", series=("road",), only=True)
    assert art.table.column_names == ["sample", "shard", "m1", "k1", "c1", "bounded", "road"]
    np.testing.assert_array_equal(art.series("road"), road.astype(np.float32))
    assert "a1" in artifact_files.read_artifact(str(path)).table.column_names


def test_atomic_path_renames_on_success_and_keeps_the_old_file_on_failure(tmp_path):
    path = tmp_path / "out.csv"
    with artifact_files.atomic_path(path) as tmp:
        assert os.path.dirname(tmp) == str(tmp_path) and tmp.endswith(
            ".tmp"
        )  # never taken for a result
        assert os.path.basename(tmp).startswith(".out.csv.")
        assert not path.exists()  # nothing at the target until the block ends
        with open(tmp, "w") as fh:
            fh.write("first\n")
    assert path.read_text() == "first\n"
    with pytest.raises(RuntimeError, match="boom"), artifact_files.atomic_path(path) as tmp:
        with open(tmp, "w") as fh:
            fh.write("half")
        raise RuntimeError("boom")
    assert path.read_text() == "first\n"
    assert os.listdir(tmp_path) == ["out.csv"]  # the temporary file is gone


def test_write_columns_csv_and_parquet_with_metadata(tmp_path):
    cols = {"distance_m": np.arange(3) * 0.05, "reported": [False, True, True]}
    artifact_files.write_columns(tmp_path / "p.csv", cols)
    back = pd.read_csv(tmp_path / "p.csv")
    np.testing.assert_array_equal(back["distance_m"], cols["distance_m"])
    artifact_files.write_columns(tmp_path / "p.parquet", cols, {"units": "m"})
    table = pq.read_table(tmp_path / "p.parquet")
    assert table.schema.metadata[b"units"] == b"m"
    assert table.column("reported").to_pylist() == [False, True, True]
    with pytest.raises(ValueError, match=r"\.csv or \.parquet"):
        artifact_files.write_columns(tmp_path / "p.xlsx", cols)
    assert sorted(os.listdir(tmp_path)) == ["p.csv", "p.parquet"]
