"""The robustness study: its layout and bookkeeping, and the chain its workflow runs.

- :mod:`~roadest.study.design` (cells, shards, blocks), :mod:`~roadest.study.seeds` (the
  random numbers), :mod:`~roadest.study.conditions` (the realism study's world),
  :mod:`~roadest.study.settings` (what each stage's artifacts depend on, and their digest),
  :mod:`~roadest.study.jobs` (each stage's typed, read-only job);
- :mod:`~roadest.study.simulation` (roads, true cars and responses, true roads, recorded
  signals), :mod:`~roadest.study.halfcars` (the half-car cells),
  :mod:`~roadest.study.reference_inputs` (the calibration drives), :mod:`~roadest.study.chain`
  (:func:`simulate`: a cell's samples as the workflow's artifacts hold them);
- :mod:`~roadest.study.estimation` (the estimators on a shard) and
  :mod:`~roadest.study.scoring` (their errors);
- :mod:`~roadest.study.sources` (the library files each stage runs) and
  :mod:`~roadest.study.adapter` (the Snakemake adapters' plumbing).

The names below are loaded on first use, so a stage's job imports only the part it runs.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "jobs": ("Samples", "RoadsJob", "ResponsesJob", "TruthJob", "NoisyJob", "EstimatesJob"),
    "simulation": (
        "roads",
        "true_cars",
        "responses",
        "true_roads",
        "recorded",
        "run_steps",
    ),
    "chain": ("simulate", "Simulation"),
    "estimation": (
        "estimate_shard",
        "estimate_block",
        "EstimatorResult",
        "estimates_columns",
        "errors_columns",
        "stored_fits",
        "block_fits",
        "up_to_date",
        "to_estimate",
        "artifacts",
    ),
}
_WHERE = {name: mod for mod, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
