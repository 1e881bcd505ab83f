"""The suite's DDS transport: loopback-only sockets by default, the network on request.

Why: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` keeps *discovery* on this host, but the
sockets stay reachable from the network. Under LOCALHOST, rmw_fastrtps (Jazzy 8.4, participant
creation in ``rmw_fastrtps_shared_cpp/src/participant.cpp``) loads the XML default profile,
then turns the built-in transports off and *appends* its own shared-memory and UDPv4
transports; that UDPv4 transport has no interface allow-list, so Fast DDS binds its input
sockets to 0.0.0.0 and opens an output socket on every interface address (seen here:
0.0.0.0:30410, 0.0.0.0:30411, 0.0.0.0:7000 and 192.0.2.2:<any> for domain 92). An XML
profile cannot remove a transport rmw adds after loading it, so LOCALHOST and loopback-only
sockets exclude each other with rmw_fastrtps.

So the default here is the profile ``data/fastdds_loopback.xml`` (shared memory + UDPv4
allowed on 127.0.0.1 only, built-in transports off, discovery by unicast to 127.0.0.1, no
multicast) with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``, the range under which
rmw_fastrtps leaves the profile's transports and discovery alone. The profile itself limits
discovery to this host (its only interface is the loopback), so the effect of LOCALHOST is kept;
nodes configured so and plain nodes under LOCALHOST or SUBNET on the same host still discover
each other.

Every entry point calls ``configure_transport()`` before ``rclpy.init`` (Fast DDS reads the
profile file once per process, when the first participant is created); so do the test
conftests and the demo, and a launcher passes ``configure_transport(env)``'s ``env`` to the
processes it starts (calling it again in a child changes nothing).

Choosing (environment variables, read by ``configure_transport``):

- default, ``RIDECOMFORT_DDS=loopback``: the loopback profile as above. ``OFF`` as discovery
  range is kept; LOCALHOST, SUBNET, SYSTEM_DEFAULT or none become SYSTEM_DEFAULT (with the
  profile, nothing leaves this host whatever the range says); ``ROS_LOCALHOST_ONLY=1``
  (deprecated, it would force LOCALHOST) is removed.
- ``RIDECOMFORT_DDS=loopback-udp``: the same without shared memory
  (``data/fastdds_loopback_udp.xml``), for a process that may be killed: with Fast DDS 2.14's
  shared memory, a subscriber process that dies (SIGKILL) can leave a publisher of its topics
  hung for good (Fast-DDS issue 6485; seen here with a SIGKILLed recorder); over UDP a dead
  peer costs only its lease. Give it to that process alone: its peers keep shared memory
  among themselves.
- ``RIDECOMFORT_DDS=network``, for a robot whose nodes run on several machines: Fast DDS's
  own defaults (shared memory + UDPv4 on every interface, multicast discovery), discovery
  range SUBNET unless ``ROS_AUTOMATIC_DISCOVERY_RANGE`` is set (``ROS_STATIC_PEERS`` works
  with it as usual). Set it in the environment of every process of the robot (for example in
  the shell or systemd unit that starts the launch).
- ``FASTRTPS_DEFAULT_PROFILES_FILE`` (or ``FASTDDS_DEFAULT_PROFILES_FILE``) already set to a
  profile of your own: it is respected and nothing of it is changed; the discovery range
  defaults to LOCALHOST as before (rmw then adds its transports to the profile's, see above).
- ``RMW_IMPLEMENTATION`` other than rmw_fastrtps: the Fast DDS profile cannot apply; the range
  defaults to LOCALHOST (discovery on this host, sockets as that middleware binds them).

Pure Python, no rclpy: importing this module starts no middleware.
"""

from __future__ import annotations

from collections.abc import MutableMapping
import os
from pathlib import Path

PACKAGE = 'ridecomfort_ros'
PROFILE_NAME = 'fastdds_loopback.xml'
#: the same without shared memory (RIDECOMFORT_DDS=loopback-udp)
UDP_PROFILE_NAME = 'fastdds_loopback_udp.xml'
# Fast DDS 2.x reads the first, 3.x (ROS 2 Kilted on) the second; both are set.
PROFILE_ENV_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
SWITCH_ENV_VAR = 'RIDECOMFORT_DDS'
LOOPBACK, LOOPBACK_UDP, NETWORK = 'loopback', 'loopback-udp', 'network'
MODES = (LOOPBACK, LOOPBACK_UDP, NETWORK)
PROFILES = {LOOPBACK: PROFILE_NAME, LOOPBACK_UDP: UDP_PROFILE_NAME}
RANGE_ENV_VAR = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
# The ranges under which rmw_fastrtps leaves the profile's transports alone.
KEPT_RANGES = ('OFF', 'SYSTEM_DEFAULT')


def loopback_profile_path(name: str = PROFILE_NAME) -> Path:
    """Return a loopback profile (``name``: the default one, or :data:`UDP_PROFILE_NAME`).

    The package's data file, else the installed ament share copy.
    """
    packaged = Path(__file__).resolve().parent / 'data' / name
    if packaged.is_file():
        return packaged
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(PACKAGE)) / name


def _is_loopback_profile(path: str) -> bool:
    """Return True for one of this package's profiles (a child inheriting a parent's configuration)."""
    name = Path(path).name
    if name not in PROFILES.values():
        return False
    try:
        return Path(path).resolve() == loopback_profile_path(name).resolve() or \
            Path(path).read_bytes() == loopback_profile_path(name).read_bytes()
    except OSError:
        return False


def transport_mode(environ: MutableMapping[str, str] = os.environ) -> str:
    """``loopback``, ``loopback-udp`` or ``network``, from ``RIDECOMFORT_DDS`` (default loopback)."""
    mode = environ.get(SWITCH_ENV_VAR, '').strip().lower() or LOOPBACK
    if mode not in MODES:
        raise ValueError(f'{SWITCH_ENV_VAR} must be {", ".join(MODES[:-1])} or {MODES[-1]}, '
                         f'not {environ[SWITCH_ENV_VAR]!r}')
    return mode


def configure_transport(environ: MutableMapping[str, str] = os.environ) -> str | None:
    """Set the DDS environment of this process (or of ``environ``, for a child) before ``rclpy.init``.

    See the module docstring for what is chosen when.

    Returns the Fast DDS profile file in effect (this package's loopback profile, or the
    user's own), or None when Fast DDS runs on its defaults (network mode, another RMW).
    Raises ValueError for an unknown ``RIDECOMFORT_DDS``.
    """
    mode = transport_mode(environ)
    user_profile = next((environ[k] for k in PROFILE_ENV_VARS if environ.get(k)), None)
    ours = user_profile is not None and _is_loopback_profile(user_profile)
    rmw = environ.get('RMW_IMPLEMENTATION', '').strip()
    if rmw and not rmw.startswith('rmw_fastrtps'):
        environ.setdefault(RANGE_ENV_VAR, 'LOCALHOST')
        return None
    if mode == NETWORK:
        if ours:    # inherited from a loopback parent: not the user's choice
            for key in PROFILE_ENV_VARS:
                environ.pop(key, None)
            user_profile = None
        environ.setdefault(RANGE_ENV_VAR, 'SUBNET')
        return user_profile
    if user_profile is not None and not ours:
        environ.setdefault(RANGE_ENV_VAR, 'LOCALHOST')
        return user_profile
    profile = str(loopback_profile_path(PROFILES[mode]))
    for key in PROFILE_ENV_VARS:
        environ[key] = profile
    if environ.get(RANGE_ENV_VAR, '').strip().upper() not in KEPT_RANGES:
        environ[RANGE_ENV_VAR] = 'SYSTEM_DEFAULT'
    if environ.get('ROS_LOCALHOST_ONLY', '').strip() == '1':
        del environ['ROS_LOCALHOST_ONLY']
    return profile
