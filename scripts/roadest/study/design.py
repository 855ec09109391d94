"""The layout of the Monte Carlo study: its cells, its shards and the blocks a job works in.

A *cell* is one combination (road class, varied parameter set, variation %, speed km/h,
SNR dB, realism condition) of a study in the config; a *shard* is a block of consecutive
Monte Carlo samples of one cell, the unit of one workflow job.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
from collections.abc import Mapping


def thawed(value):
    """A plain, mutable deep copy of nested mappings and sequences (dicts and lists)."""
    if isinstance(value, Mapping):
        return {k: thawed(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [thawed(v) for v in value]
    return value


PARAMS = ("m", "k", "c", "mkc")
"""Parameter sets a cell can vary: ``m`` varies m1, ``k`` k1, ``c`` c1, ``mkc`` all three."""
JOB_ENVIRONMENT = {
    "MALLOC_MMAP_THRESHOLD_": "4294967296",
    "MALLOC_TRIM_THRESHOLD_": "4294967296",
    "MALLOC_TOP_PAD_": "268435456",
}
"""Environment of the workflow's jobs (a user's own settings win). glibc's allocator hands
every array above its mmap threshold fresh pages from the kernel and returns them on free, so
a job that builds and drops many (samples, steps) arrays pays the first touch of each page
again and again (slow on virtualised hosts: ~3.5 ms per MB measured here). Keeping freed
memory in the heap for reuse halves the time of vehicle.simulate and of the metrics; peak
memory is unchanged."""
REFERENCES_MODULE = "roadest.study.reference_inputs"
"""The module that makes the calibration drives: imported only by an estimates job that runs
an estimator taking them, and declared among that estimator's sources by the workflow."""
BLOCK_SAMPLES = 64
"""Samples a job works on at a time on a run of :data:`BLOCK_STEPS` steps or fewer."""
BLOCK_STEPS = 9334
"""The default run's steps (140 m at 15 m/s, dt = 1 ms): longer runs get fewer samples per
block, so a job's working memory stays near that of the default whatever the road length."""


def to_float(value) -> float:
    """A config number as a float; the strings ``"inf"``, ``"+inf"``, ``".inf"`` mean +inf.

    Raises
    ------
    ValueError
        If ``value`` is neither a number nor one of those strings.
    """
    if isinstance(value, str) and value.strip().lower() in ("inf", "+inf", ".inf", "+.inf"):
        return math.inf
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"expected a number or inf, got {value!r}") from None


@dataclasses.dataclass(frozen=True, order=True)
class Cell:
    """One cell of the study.

    Attributes
    ----------
    road_class : str
        ISO 8608 class, ``"A"`` to ``"H"``.
    param : str
        Varied parameter set, one of :data:`PARAMS`.
    var_pct : float
        Variation, percent of the nominal value.
    speed_kmh : float
        Vehicle speed, km/h.
    snr_db : float
        Signal-to-noise ratio of every sensor, dB (``inf``: clean).
    condition : str
        Realism condition (:mod:`roadest.study.conditions`; ``"paper"``: the paper's world).
    """

    road_class: str
    param: str
    var_pct: float
    speed_kmh: float
    snr_db: float
    condition: str = "paper"

    def wildcards(self) -> dict[str, str]:
        """The cell as Snakemake wildcard values (formatted with :func:`fmt`)."""
        return {
            "road": self.road_class,
            "cond": self.condition,
            "param": self.param,
            "var": fmt(self.var_pct),
            "speed": fmt(self.speed_kmh),
            "snr": fmt(self.snr_db),
        }

    @classmethod
    def of(cls, road, cond, param, var, speed, snr) -> Cell:
        """The cell of wildcard values (numbers as text, :func:`fmt`, or numbers)."""
        return cls(str(road), str(param), to_float(var), to_float(speed), to_float(snr), cond)


def fmt(value) -> str:
    """Canonical text of a cell value as written in paths: ``60``, ``9.5``, ``inf``.

    Integral floats lose their ``.0``; other floats use the shortest round-trip repr.
    """
    v = to_float(value)
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if v.is_integer():
        return str(int(v))
    return repr(v)


def study_cells(config: Mapping) -> dict[str, list[Cell]]:
    """The cells of each study in ``config["studies"]``, in the config's order.

    Returns
    -------
    dict
        Study name -> list of :class:`Cell` (the full product of the study's lists, its
        ``conditions`` included: ``["paper"]`` when it lists none).
    """
    out = {}
    for name, spec in config["studies"].items():
        out[name] = [
            Cell(r, p, to_float(v), to_float(s), to_float(n), c)
            for r, p, v, s, n, c in itertools.product(
                spec["road_classes"],
                spec["parameters"],
                spec["variations_pct"],
                spec["speeds_kmh"],
                spec["snr_db"],
                spec.get("conditions", ["paper"]),
            )
        ]
    return out


def figure_cell(config: Mapping, road_class: str) -> Cell:
    """The cell of the config's ``figure_cell`` (param, var_pct, speed_kmh, snr_db) for one
    road class: the figures show its first samples."""
    fc = config["figure_cell"]
    return Cell(
        road_class,
        fc["param"],
        to_float(fc["var_pct"]),
        to_float(fc["speed_kmh"]),
        to_float(fc["snr_db"]),
    )


def cells(config: Mapping) -> list[Cell]:
    """The union of every study's cells, deduplicated and sorted."""
    return sorted({c for cs in study_cells(config).values() for c in cs})


def extra_estimators(spec: Mapping) -> dict[str, list[str]]:
    """A study's ``extra_estimators``: estimator -> the study's conditions whose cells run it
    besides the config's ``estimators`` (``{}`` when it names none)."""
    return {e: list(c) for e, c in (spec.get("extra_estimators") or {}).items()}


def cell_estimators(config: Mapping, cell: Cell) -> list[str]:
    """The estimators scored in a cell: the config's ``estimators``, then those a study
    holding the cell adds for its condition (:func:`extra_estimators`)."""
    out = list(config["estimators"])
    for name, cs in study_cells(config).items():
        if cell in cs:
            extra = extra_estimators(config["studies"][name])
            out += [e for e, conds in extra.items() if cell.condition in conds and e not in out]
    return out


def road_classes(config: Mapping, condition: str | None = None) -> list[str]:
    """The distinct road classes of the study (of its cells of one ``condition``), sorted."""
    return sorted(
        {c.road_class for c in cells(config) if condition is None or c.condition == condition}
    )


def n_shards(n_samples: int, shard_size: int) -> int:
    """Number of shards of ``shard_size`` samples that hold ``n_samples`` (the last may be short)."""
    if n_samples < 1 or shard_size < 1:
        raise ValueError(f"n_samples and shard_size must be >= 1, got {n_samples} and {shard_size}")
    return -(-int(n_samples) // int(shard_size))


def shard_range(shard: int, n_samples: int, shard_size: int) -> tuple[int, int]:
    """Sample indices ``[start, stop)`` of shard ``shard``."""
    k = n_shards(n_samples, shard_size)
    if not 0 <= int(shard) < k:
        raise ValueError(
            f"shard must be in [0, {k - 1}] for {n_samples} samples in shards of {shard_size}, got {shard}"
        )
    start = int(shard) * int(shard_size)
    return start, min(start + int(shard_size), int(n_samples))


def block_rows(steps: int) -> int:
    """Samples per block for runs of ``steps`` time steps: :data:`BLOCK_SAMPLES` up to
    :data:`BLOCK_STEPS` steps, proportionally fewer beyond (at least 1). Every stage's
    results are the same for any block size (each sample is computed on its own); the
    environment variable ``ROADEST_BLOCK_SAMPLES`` sets a smaller base (the reliability
    tests run the study in blocks of one sample to show it)."""
    base = min(BLOCK_SAMPLES, int(os.environ.get("ROADEST_BLOCK_SAMPLES", BLOCK_SAMPLES)))
    steps = max(int(steps), 1)
    return max(1, min(base, base * BLOCK_STEPS // steps))
