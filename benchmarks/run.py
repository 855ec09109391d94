"""``make bench``: roadest's benchmarks (the package benchmarks/roadest_bench/), then
benchmarks/README.md rewritten. ``python benchmarks/run.py --help`` for the options."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from roadest_bench.main import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
