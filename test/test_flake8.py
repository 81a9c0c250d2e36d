# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""ament flake8 lint over the package, as in ros2/examples."""

from pathlib import Path

import ament_flake8
from ament_flake8.main import main_with_errors
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(tmp_path):
    # ament's own configuration, single-process: flake8's worker pool can deadlock when forked
    # from a pytest process that has already run rclpy tests (their threads hold locks).
    ini = Path(ament_flake8.__file__).parent / 'configuration' / 'ament_flake8.ini'
    config = tmp_path / 'flake8.ini'
    config.write_text(ini.read_text() + '\njobs = 1\n')
    paths = [str(ROOT / p) for p in ('humanoid_vs_ros', 'test', 'setup.py')]
    rc, errors = main_with_errors(argv=['--config', str(config)] + paths)
    assert rc == 0, 'Found %d code style errors / warnings:\n' % len(errors) + '\n'.join(errors)
