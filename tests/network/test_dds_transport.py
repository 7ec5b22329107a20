"""The graph's DDS: UDP on 127.0.0.1 only, no shared memory, one domain id per graph.

Fast DDS's shared-memory transport stalls every writer of a topic when a reader's process
is SIGKILLed (Fast-DDS issue 5053), so the graph must not use it; and a graph must not
reach beyond this machine, nor another graph on another ROS_DOMAIN_ID. The starter and
the tests set this up with bringup/starter/dds_environment.py (config/fastdds_localhost.xml);
scripts/env.sh does the same for a shell.

The signals, per process, while the lockstep loop runs: Fast DDS maps its shared-memory
segments and port files (/dev/shm/fastrtps_*, data sharing's fast_datasharing_*) into
every process that uses them, so /proc/PID/maps shows them; and every UDP socket the
process holds (/proc/PID/fd against /proc/PID/net/udp) is bound to 127.0.0.1.
"""

import os
import subprocess

from ros_graph import (
    ROOT,
    Listener,
    graph_environment,
    lockstep_cell,
    private_domain,
    share,
    start_node,
    stop,
)
from sensor_msgs.msg import JointState

from dualarm_sim.bringup.starter.dds_environment import (
    PROFILE_VARIABLE,
    cell_environment,
    dds_environment,
)

SCENARIO = share('dualarm_control', 'scenarios', 'paper_section4.yaml')
PROFILE = share('dualarm_control', 'config', 'fastdds_localhost.xml')
SHARED_MEMORY = ('/dev/shm/fastrtps_', '/dev/shm/fast_datasharing')
LOOPBACK = '0100007F'          # 127.0.0.1 as /proc/net/udp writes it


def shared_memory_maps(pid: int) -> list[str]:
    """Return the Fast DDS shared-memory files a process has mapped."""
    with open(f'/proc/{pid}/maps') as maps:
        return sorted({line.split()[-1] for line in maps
                       if any(name in line for name in SHARED_MEMORY)})


def udp_sockets(pid: int) -> dict[str, list[str]]:
    """Return the local addresses (hex ip:port) of a process's UDP sockets, by family."""
    inodes = set()
    for fd in os.listdir(f'/proc/{pid}/fd'):
        with_target = os.readlink(f'/proc/{pid}/fd/{fd}') if os.path.islink(
            f'/proc/{pid}/fd/{fd}') else ''
        if with_target.startswith('socket:['):
            inodes.add(with_target[len('socket:['):-1])
    found = {}
    for family in ('udp', 'udp6'):
        with open(f'/proc/{pid}/net/{family}') as table:
            rows = [line.split() for line in table.readlines()[1:]]
        found[family] = sorted(row[1] for row in rows if row[9] in inodes)
    return found


def test_the_set_up_is_chosen_unless_the_caller_chose_another(monkeypatch):
    profile = str(PROFILE)
    assert PROFILE.is_file()
    for asked in ({}, {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'},
                  {'ROS_LOCALHOST_ONLY': '1', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'},
                  {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': 'a',
                   'FASTDDS_BUILTIN_TRANSPORTS': 'SHM'}):
        env = dds_environment(asked)
        assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT', asked
        assert env[PROFILE_VARIABLE] == profile, asked
        assert 'ROS_LOCALHOST_ONLY' not in env and 'ROS_STATIC_PEERS' not in env
    # a shell that sourced scripts/env.sh (its profile and range), then asked for localhost
    # (the ROS habit): rmw_fastrtps would add shared memory to the profile under LOCALHOST
    for after_env_sh in ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'},
                         {'ROS_LOCALHOST_ONLY': '1'},
                         {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT'}):
        env = dds_environment({PROFILE_VARIABLE: profile, **after_env_sh})
        assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT', after_env_sh
        assert env[PROFILE_VARIABLE] == profile and 'ROS_LOCALHOST_ONLY' not in env
    for chosen in ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'},
                   {PROFILE_VARIABLE: '/elsewhere.xml'},
                   {PROFILE_VARIABLE: '/elsewhere.xml',
                    'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'},
                   {PROFILE_VARIABLE: profile, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}):
        assert dds_environment(chosen) == chosen
    # the starter's nodes, and a shell that sourced scripts/env.sh, get the same
    for key in ('ROS_AUTOMATIC_DISCOVERY_RANGE', PROFILE_VARIABLE, 'ROS_LOCALHOST_ONLY'):
        monkeypatch.delenv(key, raising=False)
    starter = cell_environment(123)
    assert starter['ROS_DOMAIN_ID'] == '123'
    assert starter['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT'
    assert starter[PROFILE_VARIABLE] == profile
    shell = subprocess.run(
        ['bash', '-c', f'. {ROOT}/scripts/env.sh && echo "$ROS_AUTOMATIC_DISCOVERY_RANGE" '
                       f'&& echo "${PROFILE_VARIABLE}"'],
        env=dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST'), capture_output=True,
        text=True, check=True).stdout.split()
    assert shell == ['SYSTEM_DEFAULT', profile]

def test_the_graph_keeps_to_the_loopback_without_shared_memory():
    with private_domain() as domain_id, private_domain() as other_id:
        env = graph_environment(domain_id)
        assert env[PROFILE_VARIABLE] == str(PROFILE)
        topics = {'/leader/joint_states': JointState, '/follower/effort_command': JointState}
        listener = Listener(env, topics)
        # a graph on another domain id, as a parallel test's: it must hear nothing
        stranger = Listener(graph_environment(other_id), {'/leader/joint_states': JointState})
        processes = {name: start_node(package, name, env, files, overrides)
                     for name, (package, files, overrides) in lockstep_cell(SCENARIO).items()}
        try:
            listener.wait_for_first_messages(60.0)
            listener.start_plant()
            listener.wait(lambda: len(listener.stamps['/leader/joint_states']) >= 200 or any(
                p.poll() is not None for p in processes.values()), 120.0, '200 steps')
            assert all(p.poll() is None for p in processes.values())
            for _ in range(20):
                stranger.executor.spin_once(timeout_sec=0.05)
            looked_at = {name: p.pid for name, p in processes.items()}
            looked_at['test process (listener)'] = os.getpid()
            for name, pid in looked_at.items():
                assert shared_memory_maps(pid) == [], name
                sockets = udp_sockets(pid)
                assert sockets['udp'], (name, 'no UDP socket: not the transport in use?')
                assert sockets['udp6'] == [], (name, sockets)
                assert all(a.startswith(LOOPBACK + ':') for a in sockets['udp']), (name, sockets)
            assert stranger.messages['/leader/joint_states'] == []
        finally:
            stranger.close()
            listener.close()
            outputs = {name: stop(p) for name, p in processes.items()}
        for name, (code, output) in outputs.items():
            assert code == 0, (name, output[-3000:])

