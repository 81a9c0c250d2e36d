"""Children end with their parent (PR_SET_PDEATHSIG); where that cannot be set, one warning."""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from humanoid_vs_ros.tools import lifetime

PROBE = ('import ctypes, signal; sig = ctypes.c_int(0); '
         'ctypes.CDLL(None).prctl(2, ctypes.byref(sig)); print(sig.value)')


def _alive(pid: int) -> bool:
    """Return True while ``pid`` exists and is not a zombie."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except OSError:
        return False
    return state != 'Z'


def test_the_child_has_sigterm_as_its_parent_death_signal():
    out = subprocess.run([sys.executable, '-c', PROBE], capture_output=True, text=True,
                         preexec_fn=lifetime.die_with_parent('test'), timeout=60)
    assert out.stdout.strip() == str(int(signal.SIGTERM))
    plain = subprocess.run([sys.executable, '-c', PROBE], capture_output=True, text=True,
                           timeout=60)
    assert plain.stdout.strip() == '0'


def test_a_sigkilled_parent_takes_its_child_along(tmp_path):
    """The parent (own session, like hvs-experiment's nodes) is SIGKILLed: the child ends."""
    pid_file = tmp_path / 'child.pid'
    parent_code = (
        'import subprocess, sys, time\n'
        'from humanoid_vs_ros.tools import lifetime\n'
        'child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"],\n'
        '                         start_new_session=True,\n'
        '                         preexec_fn=lifetime.die_with_parent("test"))\n'
        f'open({str(pid_file)!r}, "w").write(str(child.pid))\n'
        'time.sleep(600)\n')
    parent = subprocess.Popen([sys.executable, '-c', parent_code])
    try:
        end = time.monotonic() + 120
        while not (pid_file.exists() and pid_file.read_text()):
            assert parent.poll() is None and time.monotonic() < end
            time.sleep(0.05)
        child = int(pid_file.read_text())
        assert _alive(child)
    finally:
        parent.kill()
        parent.wait()
    end = time.monotonic() + 60
    while _alive(child) and time.monotonic() < end:
        time.sleep(0.05)
    alive = _alive(child)
    if alive:
        os.kill(child, signal.SIGKILL)
    assert not alive, 'the child outlived its SIGKILLed parent'


def test_where_it_cannot_be_set_it_says_so_once(monkeypatch, capsys):
    monkeypatch.setattr(lifetime, '_prctl', lambda: 'no prctl in this C library (test)')
    monkeypatch.setattr(lifetime, '_warned', set())
    assert lifetime.die_with_parent('hvs-experiment') is None
    assert lifetime.die_with_parent('hvs-experiment') is None
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith('hvs-experiment: warning: cannot set PR_SET_PDEATHSIG')
    assert 'outlive' in err[0]
    # the children are still started, without the measure
    run = subprocess.run([sys.executable, '-c', PROBE], capture_output=True, text=True,
                         preexec_fn=lifetime.die_with_parent('hvs-experiment'), timeout=60)
    assert run.returncode == 0 and run.stdout.strip() == '0'
    assert capsys.readouterr().err == ''
