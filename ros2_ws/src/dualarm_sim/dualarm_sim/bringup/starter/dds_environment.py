"""The graph's DDS environment: its Fast DDS profile, localhost discovery, a private domain."""

from __future__ import annotations

from collections.abc import Mapping
import fcntl
import os
from pathlib import Path
import tempfile
import time

from dualarm_sim.bringup.starter.install_paths import share

# The graph's DDS: Fast DDS over UDP on the loopback only, no shared memory (dds_environment).
# Fast DDS's shared-memory transport stalls every writer of a topic for seconds when a
# reader's process is SIGKILLed, and a restarted reader then gets nothing (Fast-DDS issue
# 5053; measured in tests/faults/test_kill_matrix.py). ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# cannot avoid it: rmw_fastrtps then adds its own shared-memory and UDP transports to
# whatever is configured (FASTDDS_BUILTIN_TRANSPORTS and XML profiles alike). Under
# SYSTEM_DEFAULT it leaves the participant to the XML profile, which confines it to
# 127.0.0.1 (config/fastdds_localhost.xml says how; docs/multi-host.md, "DDS transport": measured).
DDS_PROFILE = ('dualarm_control', 'config', 'fastdds_localhost.xml')
PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'     # Fast DDS 2.14 (Jazzy) reads this one
# what decides a process's DDS set-up (rcl, rmw_fastrtps, Fast DDS)
DDS_VARIABLES = ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS',
                 'ROS_LOCALHOST_ONLY', PROFILE_VARIABLE, 'FASTDDS_BUILTIN_TRANSPORTS',
                 'RMW_FASTRTPS_USE_QOS_FROM_XML')
# the highest ROS_DOMAIN_ID whose UDP ports (the default port mapping, 7400 + 250 * id + ...)
# stay below 65536; 0-101 are clear of Linux's ephemeral ports too (docs.ros.org, Jazzy,
# Concepts: About Domain ID)
MAX_DOMAIN_ID = 232
# [s] Fast DDS's default lease: how long a SIGKILLed node's participant stays in the graph
GHOST_TIME = 20.0


def check_domain_id(domain_id: int) -> None:
    """Refuse a ROS_DOMAIN_ID Fast DDS has no ports for (ValueError, one line)."""
    if not 0 <= domain_id <= MAX_DOMAIN_ID:
        raise ValueError(f'--domain-id {domain_id}: ROS_DOMAIN_ID must be 0-{MAX_DOMAIN_ID} '
                         "(DDS's UDP ports for it end at 65535; 0-101 are safe on Linux)")


class DomainLock:
    """Hold a ROS_DOMAIN_ID no other cell or test on this machine holds (100-199).

    A cell in a namespace of its own on a ``requested`` id holds only that namespace of it:
    cells in other namespaces may share the domain (their names do not meet). The pinned
    domain_coordinator does not do this job: it reserves a whole id (1-100) by binding TCP
    port 32768 + id for a ``with`` block, so it can neither let cells in other namespaces
    share a requested id nor see the lock files the tests take (tests/ros_graph.py).

    Of the free ids it takes one released more than GHOST_TIME ago where there is one: a
    node SIGKILLed there (a fault test's) stays in the graph until its DDS lease ends, and
    a run beside it would take it for a stranger (bringup/starter/strangers.py).
    """

    def __init__(self, requested: int | None = None, namespace: str = '/') -> None:
        """Take ``requested`` (if given and free) or the lowest free id, long released first."""
        shared = requested is not None and namespace != '/'
        suffix = namespace.replace('/', '-') if shared else ''
        if requested is not None:
            ids = [requested]
        else:
            quiet = time.time() - GHOST_TIME
            ids = sorted(range(100, 200), key=lambda i: _released(i, suffix) > quiet)
        for domain_id in ids:
            path = Path(tempfile.gettempdir()) / f'dualarm-ros-domain-{domain_id}{suffix}.lock'
            handle = open(path, 'a')
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                handle.close()
                continue
            self.domain_id, self._handle, self._path = domain_id, handle, path
            return
        held = f' (namespace {namespace})' if shared else ''
        raise RuntimeError(f'no free ROS domain id among {ids}{held}')

    def release(self) -> None:
        """Let the id go, noting when (its lock file's time)."""
        os.utime(self._path)
        fcntl.flock(self._handle, fcntl.LOCK_UN)
        self._handle.close()


def _released(domain_id: int, suffix: str) -> float:
    """Return when a domain id's lock was last released (0: never)."""
    try:
        return (Path(tempfile.gettempdir()) /
                f'dualarm-ros-domain-{domain_id}{suffix}.lock').stat().st_mtime
    except OSError:
        return 0.0


def localhost_environment(env: Mapping[str, str]) -> dict[str, str]:
    """Return ``env`` set for a graph confined to this machine, over UDP on the loopback.

    ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT and the profile file DDS_PROFILE: no shared
    memory, every socket on 127.0.0.1, discovery by unicast to this domain's ports there.
    """
    profile = share(*DDS_PROFILE)
    if not profile.is_file():
        # without it SYSTEM_DEFAULT is Fast DDS's default: shared memory, and the whole LAN
        raise FileNotFoundError(f'the Fast DDS profile {profile} is missing: '
                                'run scripts/setup.sh')
    env = dict(env)
    for key in ('ROS_STATIC_PEERS', 'ROS_LOCALHOST_ONLY', 'RMW_FASTRTPS_USE_QOS_FROM_XML'):
        env.pop(key, None)   # peers and LOCALHOST_ONLY are ignored; QoS from XML shares memory
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'
    env[PROFILE_VARIABLE] = str(profile)
    return env


def dds_environment(env: Mapping[str, str]) -> dict[str, str]:
    """Return ``env`` with the cell's DDS set-up (localhost_environment) unless it chose its own.

    A caller chose its own with a Fast DDS profile file, or with a discovery range other than
    LOCALHOST (SUBNET across machines, say): that is kept as it is. Unset, LOCALHOST or
    ROS_LOCALHOST_ONLY=1 ask for this machine only, which the profile gives without shared
    memory; so do the set-up's own profile and range (scripts/env.sh), whatever range
    was exported after them in the localhost sense.
    """
    env = dict(env)
    scope = env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '')
    if env.get('ROS_LOCALHOST_ONLY') == '1':
        scope = 'LOCALHOST'      # rcl: it overrides the range
    profile = env.get(PROFILE_VARIABLE, '')
    if profile == str(share(*DDS_PROFILE)):
        # the set-up's own profile (a shell that sourced scripts/env.sh) is no choice of the
        # caller's, nor the range it set beside it: with LOCALHOST exported after it,
        # rmw_fastrtps would add its shared memory (measured: a dds.shm thread in every node)
        profile = ''
        if scope == 'SYSTEM_DEFAULT':
            scope = ''
    if profile or scope not in ('', 'LOCALHOST'):
        return env
    return localhost_environment(env)


def use_dds_environment(env: Mapping[str, str]) -> None:
    """Give this process the DDS set-up of ``env`` (before its first rclpy context).

    Fast DDS reads the profile file once, at the first participant of a process.
    """
    for key in DDS_VARIABLES:
        if key in env:
            os.environ[key] = env[key]
        else:
            os.environ.pop(key, None)


def cell_environment(domain_id: int) -> dict[str, str]:
    """Return the environment of the cell's processes: this one's, its DDS set-up, its domain."""
    env = dds_environment(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['PYTHONUNBUFFERED'] = '1'
    return env
