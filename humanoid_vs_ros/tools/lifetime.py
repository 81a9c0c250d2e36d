"""
Child processes that end with their parent: Linux ``PR_SET_PDEATHSIG``, and a word where not.

``hvs-experiment`` starts its nodes, and ``hvs-sweep`` its runs, in their own sessions (Ctrl-C
reaches only the parent, which stops them in order). Without more, a parent killed by SIGKILL
would leave them running for ever; :func:`die_with_parent` asks the kernel to send them SIGTERM
when the parent dies. Where that cannot be set (no ``prctl``: not Linux, or a libc without it)
the parent says so once on stderr, and the children are started all the same.
"""

import os
import signal
import sys
from typing import Callable, Optional

PR_SET_PDEATHSIG = 1
PR_GET_PDEATHSIG = 2
_warned: set = set()


def _prctl():
    """Return libc's ``prctl``, or the reason it is not available (a string)."""
    try:
        import ctypes
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError) as exc:
        return f'no prctl in this C library ({exc})'


def die_with_parent(who: str) -> Optional[Callable[[], None]]:
    """
    Return a ``preexec_fn`` (``subprocess.Popen``): the child gets SIGTERM when we die.

    None where that cannot be set, after one line on stderr per ``who``. The child also ends
    at once if this process died before the request took effect.
    """
    prctl = _prctl()
    if isinstance(prctl, str):
        if who not in _warned:
            _warned.add(who)
            print(f'{who}: warning: cannot set PR_SET_PDEATHSIG ({prctl}); its child processes '
                  f'will outlive it if it is killed (SIGKILL)', file=sys.stderr, flush=True)
        return None
    parent = os.getpid()

    def preexec() -> None:
        if prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM)) != 0:
            os.write(2, b'warning: PR_SET_PDEATHSIG refused: this process will outlive its '
                        b'parent if the parent is killed\n')
        elif os.getppid() != parent:    # the parent died between fork and prctl
            os.kill(os.getpid(), signal.SIGTERM)
    return preexec
