"""``python -m humanoid_vs_ros.tools.sweep``: the same as ``hvs-sweep``."""

import sys

from humanoid_vs_ros.tools.sweep.cli import main

sys.exit(main())
