"""
Fast DDS profiles of this package's processes (timing only: no effect on what is delivered).

Fast DDS reads the XML file named by ``FASTDDS_DEFAULT_PROFILES_FILE`` (or the older
``FASTRTPS_DEFAULT_PROFILES_FILE``) when a process creates its DDS participant (``rclpy.init``),
so :func:`use_profile` runs right before that (:func:`humanoid_vs_ros.ros.runner.run_node`, the
orchestrator, the replay, the test fixtures), never at import. Decisions (measurements: README):

* every process: a shared-memory transport with a 4 MB segment (messages up to 2 MB) next to
  UDPv4, so a 640 x 480 rgb8 image (0.9 MB) is not fragmented (Fast DDS's default segment is
  512 kB); with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` discovery stays as configured;
* every process: reliable readers answer a writer's HEARTBEAT at once
  (``heartbeatResponseDelay`` 0 instead of 5 ms);
* a clock master (``writer_heartbeat=True``): periodic heartbeats every 2 ms (default 3 s) while
  samples are unacknowledged, so that ``wait_for_all_acked`` returns within milliseconds;
* a profile file chosen by the user (either variable set to a file not written here) is left
  alone.
"""

import os
import tempfile

_TRANSPORTS = """<transport_descriptors>
<transport_descriptor><transport_id>hvs_shm</transport_id><type>SHM</type>
<segment_size>4194304</segment_size><maxMessageSize>2097152</maxMessageSize>
</transport_descriptor>
<transport_descriptor><transport_id>hvs_udp</transport_id><type>UDPv4</type>
</transport_descriptor>
</transport_descriptors>
<participant profile_name="hvs_participant" is_default_profile="true"><rtps>
<userTransports><transport_id>hvs_shm</transport_id><transport_id>hvs_udp</transport_id>
</userTransports><useBuiltinTransports>false</useBuiltinTransports>
</rtps></participant>
"""
_READER = """<data_reader profile_name="hvs_reader" is_default_profile="true"><times>
<heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
</times></data_reader>
"""
_WRITER = """<data_writer profile_name="hvs_sim_bridge_writer" is_default_profile="true"><times>
<heartbeatPeriod><sec>0</sec><nanosec>2000000</nanosec></heartbeatPeriod>
</times></data_writer>
"""
_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
_PREFIX = 'hvs_fastdds_'


def profile_xml(writer_heartbeat: bool) -> str:
    """Return the Fast DDS XML profiles (transports and reader always, writer if asked)."""
    body = _TRANSPORTS + _READER + (_WRITER if writer_heartbeat else '')
    return ('<?xml version="1.0" encoding="UTF-8" ?>\n'
            f'<dds xmlns="http://www.eprosima.com"><profiles>\n{body}</profiles></dds>\n')


def _ours(path: str) -> bool:
    return os.path.basename(path).startswith(_PREFIX)


def use_profile(writer_heartbeat: bool = False) -> str | None:
    """
    Point Fast DDS at :func:`profile_xml` for this process; return the file (None: user's).

    Once a process asked for the writer heartbeat it keeps it (the sim bridge module and the
    runner may both call this, in any order).
    """
    chosen = [os.environ[v] for v in _VARS if os.environ.get(v)]
    if any(not _ours(c) for c in chosen):
        return None
    if any(c.endswith('_w.xml') for c in chosen):
        writer_heartbeat = True
    name = f'{_PREFIX}{os.getuid()}{"_w" if writer_heartbeat else ""}.xml'
    path = os.path.join(tempfile.gettempdir(), name)
    text = profile_xml(writer_heartbeat)
    try:
        with open(path, encoding='utf-8') as f:
            current = f.read()
    except OSError:
        current = None
    if current != text:
        tmp = f'{path}.{os.getpid()}.tmp'
        with open(tmp, 'w', encoding='utf-8') as f:
            f.write(text)
        os.replace(tmp, path)
    for v in _VARS:
        os.environ[v] = path
    return path
