"""Formatting shared by the README's sections."""

from __future__ import annotations

import numpy as np
import pandas as pd


def ok(value: float, limit: float) -> str:
    """``met`` if ``value`` <= ``limit``, ``**missed**`` if not, ``not measured`` if NaN."""
    if not np.isfinite(value):
        return "not measured"
    return "met" if value <= limit else "**missed**"


def fmt_load(load) -> str:
    """A load-average triple as ``a / b / c``."""
    return " / ".join(f"{x:.2f}" for x in load)


def markdown(frame: pd.DataFrame) -> str:
    """A table in Markdown: integer columns as integers, the others with two decimals."""
    out = frame.copy()
    for col in out.columns:
        if pd.api.types.is_integer_dtype(out[col]):
            out[col] = out[col].astype(str)
    return out.to_markdown(floatfmt=".2f")
