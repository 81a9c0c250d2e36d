# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""ament pep257 docstring lint over the package, as in ros2/examples."""

from pathlib import Path

from ament_pep257.main import main
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=[str(ROOT / 'humanoid_vs_ros'), str(ROOT / 'test')])
    assert rc == 0, 'Found code style errors / warnings'
