"""``python -m roadest.cli``: the ``roadest`` command."""

import sys

from . import main

sys.exit(main())
