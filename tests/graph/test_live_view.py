"""run_cell.py --live serves the running cell to Foxglove over its WebSocket protocol.

A lockstep run of the default scenario with ``--live PORT`` (its own private ROS_DOMAIN_ID,
localhost discovery); two clients in this test, one for each subprotocol and offering only
that one (``foxglove.sdk.v1`` as Foxglove, ``foxglove.websocket.v1`` as Lichtblick and older
Foxglove), speak the protocol as those do, at once on the one cell: each reads the server's
advertisements, subscribes to the leader's joint states and wrench, and decodes the binary
messageData frames (opcode 1, subscription id, timestamp, payload) with rclpy's own
deserializer. The run is then stopped by SIGINT, as Ctrl-C would.
"""

import asyncio
import json
import math
import os
from pathlib import Path
import re
import signal
import socket
import struct
import subprocess
import sys
import time

from geometry_msgs.msg import WrenchStamped
import pytest
from rclpy.serialization import deserialize_message
from ros_graph import (
    executable,
    graph_context,
    graph_environment,
    graph_nodes,
    private_domain,
    start_node,
    stop,
)
from sensor_msgs.msg import JointState
from std_msgs.msg import String
import websockets

from dualarm_control.transport.qos import LATCHED_QOS

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'scripts' / 'run_cell.py'
SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']
MESSAGE_DATA = 1                # the server's binary opcode of a message
INTERRUPTED = 130
JOINTS = [f'leader_joint_{i}' for i in range(1, 7)]
SERVED = {'/leader/joint_states': JointState, '/leader/wrench': WrenchStamped}
TIMEOUT = 150.0                 # [s] for the cell to start and the first messages to come
STOP_TIMEOUT = 90.0             # [s] for the starter to stop the graph and write its report
SIM_TIME = 0.1                  # [s] a message stamped this late: the plant has stepped
UNKNOWN_CHANNEL = re.compile(r'Unknown channel ID: (\d+)')   # the server's status text


def free_port() -> int:
    """Return a TCP port of 127.0.0.1 that nothing listens on now."""
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


async def connect(port: int, process: subprocess.Popen, timeout: float,
                  subprotocols: list[str]):
    """Open the live view's WebSocket once it listens (the bridge starts with the graph)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return await websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=subprotocols,
                                            max_size=None)
        except OSError:
            if process.poll() is not None or time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.2)


async def take(port: int, process: subprocess.Popen, timeout: float, subprotocol: str) -> dict:
    """Offering ``subprotocol`` alone, subscribe to SERVED; return what was advertised and taken.

    The payload of the first message stamped SIM_TIME or later (the sensors' filters start
    at zero): its bytes as served, and the frame's timestamp.
    """
    deadline = time.monotonic() + timeout
    socket_ = await connect(port, process, timeout, [subprotocol])
    channels: dict[str, dict] = {}
    payloads: dict[str, tuple[int, bytes]] = {}
    subscribed: dict[int, str] = {}
    asked: dict[int, int] = {}                    # subscription id: channel id
    try:
        while len(payloads) < len(SERVED):
            left = deadline - time.monotonic()
            if left <= 0:
                pytest.fail(f'no message in {timeout} s on {sorted(set(SERVED) - set(payloads))}'
                            f' (advertised: {sorted(channels)})')
            frame = await asyncio.wait_for(socket_.recv(), left)
            if isinstance(frame, str):
                message = json.loads(frame)
                if message.get('op') == 'advertise':      # a topic seen again: a new id
                    wanted = [c for c in message['channels'] if c['topic'] in SERVED]
                    channels.update({c['topic']: c for c in message['channels']})
                    requests = []
                    for channel in wanted:
                        subscribed[len(subscribed) + 1] = channel['topic']
                        requests.append({'id': len(subscribed), 'channelId': channel['id']})
                        asked[len(subscribed)] = channel['id']
                    if requests:
                        await socket_.send(json.dumps({'op': 'subscribe',
                                                       'subscriptions': requests}))
                refused = UNKNOWN_CHANNEL.fullmatch(message.get('message', ''))
                if message.get('op') == 'status' and refused:
                    # foxglove-sdk 0.30's race: a new channel's advertisement can reach the
                    # client before the server takes subscriptions to it (about 1 run in 3
                    # here); a client asks again, as the status invites
                    await asyncio.sleep(0.05)
                    again = [{'id': sub, 'channelId': ch} for sub, ch in asked.items()
                             if ch == int(refused.group(1))]
                    await socket_.send(json.dumps({'op': 'subscribe', 'subscriptions': again}))
                continue
            assert frame[0] == MESSAGE_DATA, f'unexpected binary opcode {frame[0]}'
            subscription, stamp = struct.unpack_from('<IQ', frame, 1)
            topic = subscribed[subscription]
            header = deserialize_message(bytes(frame[13:]), SERVED[topic]).header
            if header.stamp.sec + header.stamp.nanosec * 1e-9 >= SIM_TIME:
                payloads.setdefault(topic, (stamp, bytes(frame[13:])))
        return {'channels': channels, 'payloads': payloads,
                'subprotocol': socket_.subprotocol}
    finally:
        await socket_.close()


async def take_each(port: int, process: subprocess.Popen, timeout: float) -> dict:
    """Return, by subprotocol, what a client of it took (:func:`take`) or the error it met."""
    taken = await asyncio.gather(*(take(port, process, timeout, subprotocol)
                                   for subprotocol in SUBPROTOCOLS), return_exceptions=True)
    return dict(zip(SUBPROTOCOLS, taken, strict=True))


@pytest.fixture(scope='module')
def live_run(tmp_path_factory) -> dict:
    """Run the cell with --live, a client of each subprotocol at once; stop it by SIGINT.

    Return what each client took (or its error), the starter's exit code, its output and
    its report folder.
    """
    report = tmp_path_factory.mktemp('live_run')
    port = free_port()
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env.pop('ROS_STATIC_PEERS', None)
    output = report / 'run_cell.txt'
    with open(output, 'w') as out:
        # the starter takes a free private ROS_DOMAIN_ID (100-199) under a lock
        process = subprocess.Popen(
            [sys.executable, str(SCRIPT), '--report', str(report), '--no-record',
             '--live', str(port)], env=env, stdout=out, stderr=subprocess.STDOUT,
            start_new_session=True)
    try:
        # ~3 s once the cell is up (~9 s in all); minutes on a machine loaded 10 deep
        taken = asyncio.run(take_each(port, process, TIMEOUT))
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGINT)
        try:
            code = process.wait(timeout=STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            print(output.read_text())
            raise
    return {'taken': taken, 'code': code, 'output': output.read_text(), 'port': port,
            'report': report}


@pytest.mark.parametrize('subprotocol', SUBPROTOCOLS)
def test_live_view_serves_joint_states_and_wrenches(live_run, subprotocol):
    """A client of the subprotocol subscribes and decodes a JointState and a WrenchStamped."""
    taken = live_run['taken'][subprotocol]
    if isinstance(taken, BaseException):
        print(live_run['output'])               # the starter's lines, with the failure
        raise taken
    assert taken['subprotocol'] == subprotocol

    channels = taken['channels']
    assert '/diagnostics' in channels, sorted(channels)
    schemas = {'/leader/joint_states': ('sensor_msgs/msg/JointState', [
                   'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']),
               '/leader/wrench': ('geometry_msgs/msg/WrenchStamped', [
                   'MSG: std_msgs/Header', 'MSG: geometry_msgs/Wrench',
                   'MSG: geometry_msgs/Vector3']),
               '/diagnostics': ('diagnostic_msgs/msg/DiagnosticArray', [
                   'MSG: diagnostic_msgs/DiagnosticStatus', 'MSG: diagnostic_msgs/KeyValue'])}
    for topic, (name, dependencies) in schemas.items():
        channel = channels[topic]
        assert (channel['encoding'], channel['schemaName'], channel['schemaEncoding']) == (
            'cdr', name, 'ros2msg')
        for dependency in dependencies:
            assert dependency in channel['schema'], (topic, dependency)

    now = time.time_ns()
    for topic, (stamp, _) in taken['payloads'].items():
        assert abs(stamp - now) < 120e9, (topic, stamp, now)     # reception time, wall clock
    state = deserialize_message(taken['payloads']['/leader/joint_states'][1], JointState)
    assert list(state.name) == JOINTS
    assert len(state.position) == 6 and all(map(math.isfinite, state.position))
    assert len(state.velocity) == 6 and all(map(math.isfinite, state.velocity))
    wrench = deserialize_message(taken['payloads']['/leader/wrench'][1], WrenchStamped)
    assert wrench.header.frame_id == 'leader_ft_sensor'
    values = [wrench.wrench.force.x, wrench.wrench.force.y, wrench.wrench.force.z,
              wrench.wrench.torque.x, wrench.wrench.torque.y, wrench.wrench.torque.z]
    assert all(map(math.isfinite, values)), values
    assert any(values), values                         # the sensor measures, stepped


def test_live_view_stops_with_the_cell(live_run):
    """The starter names the URL, and the bridge stops cleanly by SIGINT with the cell."""
    text = live_run['output']
    assert f"ws://127.0.0.1:{live_run['port']}" in text and 'Foxglove WebSocket' in text, text
    assert live_run['code'] in (0, INTERRUPTED), text
    report = live_run['report']
    assert json.loads((report / 'report.json').read_text())['exit_codes']['live_view'] == 0
    log = (report / 'live_view.log').read_text()
    assert 'served' in log, log


async def first_message(port: int, topic: str, timeout: float):
    """Connect, subscribe to ``topic`` once advertised; return (socket, first payload)."""
    deadline = time.monotonic() + timeout
    socket_ = await websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=SUBPROTOCOLS)
    while True:
        frame = await asyncio.wait_for(socket_.recv(), deadline - time.monotonic())
        if isinstance(frame, bytes):
            return socket_, bytes(frame[13:])
        message = json.loads(frame)
        for channel in message.get('channels', []) if message['op'] == 'advertise' else []:
            if channel['topic'] == topic:
                await socket_.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                    {'id': 7, 'channelId': channel['id']}]}))


async def two_clients(port: int, topic: str, timeout: float) -> list[bytes]:
    """Return what a client, then a second one while the first stays, first get on topic."""
    first, payload = await first_message(port, topic, timeout)
    try:
        second, later = await first_message(port, topic, timeout)
        await second.close()
    finally:
        await first.close()
    return [payload, later]


def test_a_latched_value_reaches_every_client():
    """A transient-local topic's value, published once, reaches a client that comes later.

    The first client's subscription makes the bridge subscribe (transient local: it gets
    the value published before); a second client joins a topic already subscribed, and
    gets the value the bridge kept.
    """
    with graph_context() as context, graph_nodes(context, 'latched_publisher') as (node,):
        publisher = node.create_publisher(String, '/live_view_test/latched', LATCHED_QOS)
        publisher.publish(String(data='load 8.0 kg'))
        port = free_port()
        bridge = start_node('dualarm_sim', 'live_view',
                            graph_environment(int(os.environ['ROS_DOMAIN_ID'])),
                            overrides=[f'port:={port}'])
        try:
            deadline = time.monotonic() + 30.0
            while True:
                try:
                    payloads = asyncio.run(two_clients(port, '/live_view_test/latched', 30.0))
                    break
                except ConnectionRefusedError:  # not listening yet
                    assert bridge.poll() is None and time.monotonic() < deadline
                    time.sleep(0.2)
        finally:
            code, output = stop(bridge)
    assert code == 0, output
    assert [deserialize_message(p, String).data for p in payloads] == ['load 8.0 kg'] * 2


def test_live_view_refuses_a_port_in_use():
    """A port already taken: the bridge exits 2 with a FATAL line that names it."""
    with socket.socket() as taken, private_domain() as domain_id:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        process = subprocess.run(
            [str(executable('dualarm_sim', 'live_view')), '--ros-args', '-p',
             f'port:={port}'], env=graph_environment(domain_id), capture_output=True,
            text=True, timeout=30)
    assert process.returncode == 2, process.stdout + process.stderr
    assert f'127.0.0.1:{port}' in process.stdout + process.stderr
