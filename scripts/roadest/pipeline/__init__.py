"""The study's pipeline: the simulation chain and the estimation of a shard, on typed,
read-only job settings.

docs/modules.md (roadest.pipeline) has the model, the reasoning and the measurements.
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
        "simulate",
        "Simulation",
    ),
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
