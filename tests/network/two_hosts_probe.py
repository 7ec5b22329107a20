"""The two-hosts test's listener: runs on one 'host' (a network namespace), records, reports.

``python two_hosts_probe.py OUT.json`` (inside ``ip netns exec``). It subscribes what the test
checks, each message kept with its reception time (``time.monotonic()``: one clock for every
namespace of the machine, so the test can cut the record into its phases), and talks to the
test over its standard streams, one line each way:

- it prints ``ready`` once every loop topic has delivered a message (every data path of the
  graph is up: an unstarted plant sends state 0 again and again and every node answers);
- on ``start`` it calls /sim/start and prints ``started``;
- every 0.2 s it prints ``progress {"t": ..., "step": ..., "heard": {...}}``: the newest
  leader state's step and the messages kept per topic.

On SIGINT it writes everything to OUT.json and exits 0.
"""

from __future__ import annotations

import json
import math
import queue
import signal
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from dualarm_msgs.msg import CompensationStatus, LeaderTracking, LoadEstimate

# an answer of every node: the arms' commands, the supervisor's status, an estimate
READY_TOPICS = ('/leader/joint_states', '/follower/joint_states', '/leader/effort_command',
                '/follower/effort_command', '/leader/tracking', '/compensation/status',
                '/load_estimate')
PROGRESS_PERIOD = 0.2     # [s]
STEP_NS = 1_000_000       # the scenario's dt


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _finite(*values) -> bool:
    return all(math.isfinite(v) for v in values)


class Probe:
    """Subscriptions that keep compact records of what the test checks."""

    def __init__(self) -> None:
        """Subscribe every recorded topic."""
        self.node = rclpy.create_node('two_hosts_probe')
        self.records: dict[str, list] = {}
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        subscribe = self.node.create_subscription
        for role in ('leader', 'follower'):
            subscribe(JointState, f'/{role}/joint_states',
                      lambda m, t=f'/{role}/joint_states': self._joint_state(t, m), qos)
            subscribe(WrenchStamped, f'/{role}/wrench',
                      lambda m, t=f'/{role}/wrench': self._wrench(t, m), qos)
            subscribe(JointState, f'/{role}/effort_command',
                      lambda m, t=f'/{role}/effort_command': self._keep(t, [_stamp(m)]), qos)
        subscribe(LeaderTracking, '/leader/tracking', self._tracking, qos)
        subscribe(CompensationStatus, '/compensation/status', lambda m: self._keep(
            '/compensation/status', [_stamp(m), bool(m.compensation_active)]), qos)
        kept = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)   # the estimator's
        subscribe(LoadEstimate, '/load_estimate',
                  lambda m: self._keep('/load_estimate', [_stamp(m), int(m.status)]), kept)
        subscribe(DiagnosticArray, '/diagnostics', self._diagnostics, qos)

    def _keep(self, topic: str, record: list) -> None:
        self.records.setdefault(topic, []).append([time.monotonic(), *record])

    def _joint_state(self, topic: str, msg: JointState) -> None:
        finite = _finite(*msg.position, *msg.velocity, *msg.effort)
        self._keep(topic, [_stamp(msg), list(msg.effort), finite])

    def _wrench(self, topic: str, msg: WrenchStamped) -> None:
        f, n = msg.wrench.force, msg.wrench.torque
        self._keep(topic, [_stamp(msg), math.hypot(f.x, f.y, f.z), math.hypot(n.x, n.y, n.z),
                           _finite(f.x, f.y, f.z, n.x, n.y, n.z)])

    def _tracking(self, msg: LeaderTracking) -> None:
        self._keep('/leader/tracking', [_stamp(msg), msg.position_error_norm,
                                        any(msg.joint_at_torque_limit)])

    def _diagnostics(self, msg: DiagnosticArray) -> None:
        sent = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9   # the node's wall clock
        for status in msg.status:
            level = ord(status.level) if isinstance(status.level, bytes) else int(status.level)
            self._keep('/diagnostics', [sent, status.name, level, status.message,
                                        {v.key: v.value for v in status.values}])

    def newest_step(self) -> int:
        states = self.records.get('/leader/joint_states')
        return max(r[1] for r in states[-50:]) // STEP_NS if states else -1


def _say(line: str) -> None:
    sys.stdout.write(line + '\n')
    sys.stdout.flush()


def main() -> None:
    """Record until SIGINT, then write OUT.json."""
    out = sys.argv[1]
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    probe = Probe()
    executor = SingleThreadedExecutor()
    executor.add_node(probe.node)
    stopping = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stopping.set())
    commands: queue.Queue[str] = queue.Queue()

    def read_commands() -> None:
        for line in sys.stdin:
            commands.put(line.strip())

    threading.Thread(target=read_commands, daemon=True).start()
    client = probe.node.create_client(Trigger, '/sim/start')
    ready = False
    start_future = None
    next_progress = time.monotonic()
    while not stopping.is_set():
        executor.spin_once(timeout_sec=0.02)
        if not ready and all(probe.records.get(t) for t in READY_TOPICS):
            ready = True
            _say('ready')
        while not commands.empty():
            if commands.get() == 'start' and client.wait_for_service(timeout_sec=5.0):
                start_future = client.call_async(Trigger.Request())
        if start_future is not None and start_future.done():
            _say('started' if start_future.result().success else 'start refused')
            start_future = None
        if time.monotonic() >= next_progress:
            next_progress += PROGRESS_PERIOD
            _say('progress ' + json.dumps({
                't': time.monotonic(), 'step': probe.newest_step(),
                'heard': {t: len(r) for t, r in probe.records.items()}}))
    with open(out, 'w') as handle:
        json.dump(probe.records, handle)
    probe.node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
