"""
Isolation of a ROS 2 graph: a reserved ROS_DOMAIN_ID and localhost-only discovery.

:func:`reserve_domain_id` picks a domain ID that no other ``humanoid_vs_ros`` process on this
machine holds, by taking an exclusive ``flock`` on ``$TMPDIR/hvs_ros_domain_<id>.lock``; the lock
lives as long as the returned object (or the process). Discovery is confined to the machine with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (Jazzy), so experiments and tests never talk to other
hosts. To run nodes across two machines on purpose, set ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``
and the same explicit ``ROS_DOMAIN_ID`` on both (see README).
"""

from dataclasses import dataclass
import fcntl
import os
from pathlib import Path
import tempfile

#: Domain IDs used by this package (0 is the ROS default; avoid it and the upper end).
DOMAIN_RANGE = range(40, 100)


@dataclass
class DomainReservation:
    """A held domain ID; ``release()`` (or process exit) frees it."""

    domain_id: int
    _fd: int

    def release(self) -> None:
        """Release the lock."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def env(self, base: dict | None = None) -> dict:
        """Return a copy of ``base`` (default os.environ) with the isolation variables set."""
        env = dict(os.environ if base is None else base)
        env['ROS_DOMAIN_ID'] = str(self.domain_id)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env.pop('ROS_STATIC_PEERS', None)
        return env


def reserve_domain_id(preferred: int | None = None) -> DomainReservation:
    """Reserve a free domain ID (``preferred`` first if given); raise RuntimeError if none."""
    candidates = list(DOMAIN_RANGE)
    start = (os.getpid() % len(candidates))
    candidates = candidates[start:] + candidates[:start]
    if preferred is not None:
        candidates = [preferred] + [c for c in candidates if c != preferred]
    lockdir = Path(tempfile.gettempdir())
    for did in candidates:
        fd = os.open(lockdir / f'hvs_ros_domain_{did}.lock', os.O_CREAT | os.O_RDWR, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        return DomainReservation(did, fd)
    raise RuntimeError(f'no free ROS domain ID in {DOMAIN_RANGE}')


def isolate_this_process(preferred: int | None = None) -> DomainReservation:
    """Reserve a domain and set the isolation variables in ``os.environ`` (before rclpy.init)."""
    res = reserve_domain_id(preferred)
    os.environ.update({'ROS_DOMAIN_ID': str(res.domain_id),
                       'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    os.environ.pop('ROS_STATIC_PEERS', None)
    return res
