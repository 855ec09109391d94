"""``python -m roadest_bench`` (with benchmarks/ on the path): as ``benchmarks/run.py``."""

import sys

from .main import main

sys.exit(main())
