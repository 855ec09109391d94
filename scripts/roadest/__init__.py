"""roadest: road profile estimation from vehicle responses, and its Monte Carlo robustness study.

SI units throughout; random generators are passed in as ``rng``. Submodules load on first
use (``roadest.iso8608`` or ``from roadest import iso8608``), so a workflow job pays only for
what it imports. docs/design.md maps the modules.
"""

import importlib
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("roadest")
except PackageNotFoundError:  # the library on sys.path without being installed
    __version__ = "unknown"
__all__ = ["estimators", "iri", "iso8608", "metrics", "noise", "report", "vehicle"]


def __getattr__(name: str):
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
