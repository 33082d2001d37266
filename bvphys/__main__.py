"""``python -m bvphys``."""

import sys

from bvphys.cli import main

sys.exit(main())
