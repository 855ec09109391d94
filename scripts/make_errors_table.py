"""Snakemake adapter: every errors shard of the study into results/tables/errors.parquet."""

import pyarrow as pa

from roadest import artifact_files
from roadest.study import adapter as _adapter
from roadest.study import settings

KEYS = ["road_class", "param", "var_pct", "speed_kmh", "snr_db", "condition", "estimator"]
"""The errors table's order: by cell, estimator and sample."""


def main(snakemake):
    with _adapter.logged(snakemake, "errors_table") as log:
        tables, hashes = [], []
        for path, keys in zip(snakemake.input.shards, snakemake.params.expect, strict=True):
            # a complete shard of another cell or estimator, copied or misplaced, is refused
            art = artifact_files.read_artifact(path, expect_meta=keys, stage="errors")
            rows = art.meta["sample_stop"] - art.meta["sample_start"]
            if art.n_rows != rows:
                raise ValueError(f"{path}: holds {art.n_rows} rows, its sample range {rows}")
            tables.append(art.table.replace_schema_metadata(None))
            hashes.append(art.meta["config_hash"])
        table = pa.concat_tables(tables).sort_by([(k, "ascending") for k in KEYS + ["sample"]])
        meta = {"stage": "errors", "aggregate": True, "shards": len(tables)}
        meta["config_hash"] = settings.digest(sorted(hashes))
        meta |= {k: art.meta[k] for k in ("band_cycles_per_m", "margin_m")}
        artifact_files.write_artifact(table, snakemake.output[0], meta)
        log.info("%d rows from %d shards", table.num_rows, len(tables))


_adapter.run(main, snakemake)  # noqa: F821
