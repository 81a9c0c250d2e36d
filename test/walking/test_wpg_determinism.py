"""The walking QP gives bit-identical plans whatever the process's memory layout."""

import os
from pathlib import Path
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[2]

#: 6 s of walking with a varying reference; prints a digest of the CoM and ZMP samples.
WALK = """
import hashlib
import numpy as np
from humanoid_vs_ros.walking.generator import WalkingPatternGenerator
from humanoid_vs_ros.walking import mpc
gen = WalkingPatternGenerator()
h = hashlib.sha256()
for k in range(600):
    v = np.array([0.06 + 0.02 * np.sin(k / 50), 0.01 * np.cos(k / 30), 0.05 * np.sin(k / 70)])
    s = gen.step(v)
    h.update(np.asarray(s.com_pos, float).tobytes())
    h.update(np.asarray(s.zmp, float).tobytes())
print(mpc.proxsuite._submodule.__name__, h.hexdigest())
"""


def _walk(pad: int) -> str:
    env = dict(os.environ, HVS_LAYOUT_PAD='x' * pad)
    out = subprocess.run([sys.executable, '-c', WALK], cwd=ROOT, env=env, check=True,
                         capture_output=True, text=True, timeout=300)
    return out.stdout.strip()


def test_the_plan_does_not_depend_on_the_memory_layout():
    """
    The environment's size moves the heap and stack; the plan must not move with them.

    With ProxSuite's AVX2 build two of these layouts gave plans 1e-16 apart (the closed loop
    then drifted by millimetres); the baseline build must give one digest.
    """
    digests = {pad: _walk(pad) for pad in (0, 100, 500, 1000, 2000, 4000, 4100, 8000)}
    assert all(d.startswith('proxsuite.proxsuite_pywrap ') for d in digests.values()), digests
    assert len(set(digests.values())) == 1, digests


def test_importing_another_proxsuite_build_first_is_refused_by_name():
    code = 'import qpsolvers\nimport humanoid_vs_ros.walking.mpc\n'
    out = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode != 0
    assert 'import humanoid_vs_ros.walking first' in out.stderr
