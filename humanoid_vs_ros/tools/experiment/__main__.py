"""``python -m humanoid_vs_ros.tools.experiment``: the same as ``hvs-experiment``."""

import sys

from humanoid_vs_ros.tools.experiment.cli import main

sys.exit(main())
