"""The run's observer: a node that keeps every message of the loop's topics by stamp."""

from __future__ import annotations

import contextlib
import gc
import json
import math
import time

from dualarm_control.exchange import stamp_nanoseconds
from dualarm_control.transport.cdr import cdr_stamp
from dualarm_sim.bringup.starter.processes import Interruption

CHECK_PERIOD = 1e-3    # [s] wall time between two checks of what the monitor waits for
DRAIN_BUDGET = 2e-2    # [s] composed: intra-process deliveries between two looks at DDS

def message_stamp(msg) -> int:
    """Return a message's header stamp [ns]."""
    return stamp_nanoseconds(msg.header.stamp.sec, msg.header.stamp.nanosec)


class Monitor:
    """The run's observer: every message of the loop's topics, kept by stamp.

    Over separate processes the loop's topics are taken raw (CDR bytes, the stamp read from
    the header) and deserialized after the run (:meth:`decoded`): the monitor listens to
    every step of eight topics and shares the machine's cores with the graph. A lockstep run
    that records need not: once the plant is started the monitor keeps listening to the
    tracking only (:meth:`narrow`; it has heard all eight at the start, the evidence that
    every data path is up) and :meth:`take_from_bag` fills in the others after the run from
    the recorder's bag (the recorder takes every message anyway; the monitor's own seven
    receptions a step slow the five-process graph: docs/performance.md). Composed
    (``raw=False``), the intra-process bus hands it the messages themselves; they stay to
    the end of the run (some 10^5 objects a second), so every FREEZE_EVERY of them what
    lives is frozen (runner.freeze_heap): else Python's collector visited them all again in
    every older collection. Without a collection first: the cell's steady state makes no
    cyclic garbage for it to find, so nothing is frozen that a collection would have freed.
    """

    FREEZE_EVERY = 512

    TOPICS = {
        '/leader/tracking': ('dualarm_msgs.msg', 'LeaderTracking'),
        '/compensation/status': ('dualarm_msgs.msg', 'CompensationStatus'),
        '/leader/wrench': ('geometry_msgs.msg', 'WrenchStamped'),
        '/follower/wrench': ('geometry_msgs.msg', 'WrenchStamped'),
        '/leader/joint_states': ('sensor_msgs.msg', 'JointState'),
        '/follower/compensation_wrench': ('geometry_msgs.msg', 'WrenchStamped'),
        '/leader/effort_command': ('sensor_msgs.msg', 'JointState'),
        '/follower/effort_command': ('sensor_msgs.msg', 'JointState'),
    }

    def __init__(self, depth: int, raw: bool = True, namespace: str = '/') -> None:
        """Create the node and its subscriptions (rclpy already initialised).

        In the cell's ``namespace``: the topics are kept under their names in the cell
        (``TOPICS``), subscribed to relative, so resolved in it.
        """
        import importlib

        import rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from dualarm_control.transport.runner import make_executor

        self.node = rclpy.create_node('cell_monitor', namespace=namespace)
        self.executor = make_executor()
        self.bus = None        # composed: the IntraProcessBus of the nodes (see composed.compose)
        self.interruption: Interruption | None = None   # stop signals held while it spins
        self.executor.add_node(self.node)
        self.messages: dict[str, dict[int, object]] = {t: {} for t in self.TOPICS}
        self.counts = {t: 0 for t in self.TOPICS}
        self.listened = tuple(self.TOPICS)           # the loop topics subscribed to
        self._subscriptions = {}
        self._unfrozen = 0          # messages kept (not bytes) since the last gc.freeze
        self._types = {topic: getattr(importlib.import_module(module), name)
                       for topic, (module, name) in self.TOPICS.items()}
        self._recorder_status = '{}'
        from std_msgs.msg import String

        from dualarm_control.transport.qos import LATCHED_QOS
        self.node.create_subscription(String, 'recorder/status', self._recorder_callback,
                                      LATCHED_QOS)
        self._plant_status: dict = {}
        self.node.create_subscription(String, 'sim/status', self._plant_status_callback,
                                      LATCHED_QOS)
        from rclpy.qos import DurabilityPolicy

        from dualarm_msgs.msg import LoadEstimate
        # every estimate (its history is the convergence plot) and the simulator's truth
        self.estimates: list = []
        self.truth: list = []
        kept = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(LoadEstimate, 'load_estimate', self.estimates.append,
                                      kept)
        self.node.create_subscription(LoadEstimate, 'sim/load_parameters', self.truth.append,
                                      kept)
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
        for topic in self.listened:
            self._subscriptions[topic] = self.node.create_subscription(
                self._types[topic], topic[1:], lambda data, t=topic: self._keep(t, data), qos,
                raw=raw)

    def _recorder_callback(self, msg) -> None:
        self._recorder_status = msg.data

    def _plant_status_callback(self, msg) -> None:
        self._plant_status = json.loads(msg.data)

    def plant_status(self) -> dict:
        """Return the plant's last /sim/status (empty before the first)."""
        return dict(self._plant_status)

    def recorder_status(self) -> dict:
        """Return the recorder's last word: messages and newest stamp written, per topic.

        The topics by their names in the cell (as ``TOPICS``).
        """
        from dualarm_sim.bringup.bag import cell_topic

        status = json.loads(self._recorder_status)
        namespace = self.node.get_namespace()
        return {key: {cell_topic(topic, namespace): value
                      for topic, value in status.get(key, {}).items()}
                for key in ('messages', 'newest_stamp_ns')}

    def _keep(self, topic: str, data) -> None:
        """Keep a loop message (CDR bytes or the message) by its stamp, the first of each."""
        self.counts[topic] += 1
        if isinstance(data, bytes):
            self.messages[topic].setdefault(cdr_stamp(data), data)
        else:
            self.messages[topic].setdefault(message_stamp(data), data)
            self._unfrozen += 1
            if self._unfrozen >= self.FREEZE_EVERY:
                self._unfrozen = 0
                gc.freeze()

    def narrow(self, topics: tuple[str, ...]) -> None:
        """Stop listening to the loop topics but ``topics`` (the rest: take_from_bag)."""
        for topic in self.listened:
            if topic not in topics:
                self.node.destroy_subscription(self._subscriptions.pop(topic))
        self.listened = tuple(topics)

    def heard_all(self, condition) -> bool:
        """Whether ``condition(kept)`` holds for the kept messages of every listened topic."""
        return all(condition(self.messages[topic]) for topic in self.listened)

    def take_from_bag(self, topic: str, data: bytes) -> None:
        """Keep a loop message read from the run's bag where the monitor did not hear it.

        The bag fills in the topics not listened to, and whatever a listened one missed (a
        monitor that fell behind on a slow machine, or stopped by a signal before the
        plant): what the monitor keeps is then the run's whole record. Not counted in
        ``counts`` (what the monitor heard itself).
        """
        if topic in self.messages and len(data) >= 12:
            self.messages[topic].setdefault(cdr_stamp(data), data)

    def decoded(self, topic: str) -> dict[int, object]:
        """Return the messages kept of ``topic`` by stamp, the raw ones deserialized in place."""
        from dualarm_control.transport import cdr

        kept, msg_type = self.messages[topic], self._types[topic]
        for stamp, data in kept.items():
            if isinstance(data, bytes):
                kept[stamp] = cdr.deserialize(data, msg_type)
        return kept

    def spin_while_busy(self, quiet: float = 0.3, limit: float = 5.0) -> None:
        """Spin until no loop message came for ``quiet`` s (at most ``limit`` s)."""
        deadline = time.monotonic() + limit
        total, since = -1, time.monotonic()
        while time.monotonic() < deadline:
            if sum(self.counts.values()) != total:
                total, since = sum(self.counts.values()), time.monotonic()
            elif time.monotonic() - since > quiet:
                return
            self.spin_once(0.02)

    def spin_once(self, timeout: float) -> None:
        """Run what is due: queued intra-process messages (composed), else one DDS callback.

        With messages queued on the bus, they are delivered for DRAIN_BUDGET; if some are
        still queued then (a lockstep chain never ends), whatever DDS has ready is run
        without waiting (services, timers, latched topics), else the next call waits for
        it. Without queued messages the executor waits up to ``timeout`` s for one
        callback (a spin_once that finds nothing, after each step's messages, would cost a
        composed --realtime run a tenth of its 1 ms step). A stop signal meanwhile is raised
        (KeyboardInterrupt) once it returns: raised inside rclpy's C++ (a callback of the
        executor's into Python), it would abort the starter (std::terminate, exit -6).
        """
        with self.interruption.deferred() if self.interruption else contextlib.nullcontext():
            if self.bus is not None and self.bus.pending:
                self.bus.drain(DRAIN_BUDGET)
                if self.bus.pending:
                    self.executor.spin_once(timeout_sec=0.0)
            else:
                self.executor.spin_once(timeout_sec=timeout)

    def spin_a_little(self) -> None:
        """Spin once, waiting up to 50 ms: for a caller that waits on the graph."""
        self.spin_once(0.05)

    def spin_until(self, done, timeout: float, what: str, tick=None) -> None:
        """Spin until ``done()``; raise TimeoutError naming ``what`` after ``timeout`` s.

        ``done()`` and ``tick()`` are called at most every CHECK_PERIOD: a spin runs one
        callback, and a step has some 25 of them.
        """
        now = time.monotonic()
        deadline, checked = now + timeout, -math.inf
        while True:
            if now - checked >= CHECK_PERIOD:
                if done():
                    return
                if tick is not None:
                    tick()
                checked = now
            if now > deadline:
                raise TimeoutError(f'timed out after {timeout:g} s waiting for {what}')
            self.spin_once(0.05)
            now = time.monotonic()

    def start_plant(self, timeout: float) -> None:
        """Call /sim/start and wait for its answer."""
        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, 'sim/start')
        self.spin_until(client.service_is_ready, timeout,
                        f"the {self.node.resolve_service_name('sim/start')} service")
        future = client.call_async(Trigger.Request())
        self.spin_until(future.done, timeout, 'the answer of /sim/start')
        if not future.result().success:
            raise RuntimeError(f'/sim/start refused: {future.result().message}')


def topic_series(monitor: Monitor, topic: str, steps: int) -> list:
    """Return the first ``steps`` messages the monitor kept of ``topic``, by stamp."""
    messages = monitor.decoded(topic)
    return [messages[s] for s in sorted(messages)][:steps]


def recording_target(monitor: Monitor, realtime: bool, last: int,
                     period_ns: int) -> dict[str, int]:
    """Return, per loop topic, the newest stamp the recorder must have written at the end.

    Lockstep to its last step: every topic's last step. Otherwise (realtime, or a
    protective stop that ended the run early): what the monitor heard of the topics it
    listens to, and the plant's last state on the plant's own topics.
    """
    status = monitor.plant_status()
    if not realtime and not status.get('protective_stop'):
        return dict.fromkeys(monitor.TOPICS, last)
    target = {topic: max(monitor.messages[topic]) for topic in monitor.listened
              if monitor.messages[topic]}
    final = int(status.get('step', 0)) * period_ns
    for topic in ('/leader/joint_states', '/follower/joint_states', '/leader/wrench',
                  '/follower/wrench'):
        target[topic] = max(target.get(topic, 0), final)
    return target
