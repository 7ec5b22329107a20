"""What every node of the cell says about its inputs: rejections, stamp order, watchdogs.

A node holds one :class:`NodeHealth`. Each subscriber checks its message (conversions.py
raises MessageError for non-finite numbers, missing or unknown joints, wrong lengths; the
node checks frame ids) and calls :meth:`NodeHealth.reject` when it fails: the message is
counted by topic, warned about at most once a second per topic, and never reaches a
command. :meth:`NodeHealth.in_order` refuses a stamp older than the newest accepted one on
its topic (a resent state has the same stamp and passes), except when time started again
(a restarted simulator): RESTART_AFTER valid messages in a row older than the newest and
not decreasing among themselves (a new run's states, or its state 0 resent until it
starts). A stray old stamp, or a burst of random ones, never makes that many. Then
every topic's order is forgotten and the node's ``on_restart`` runs (it drops what it kept
of the old run). :meth:`NodeHealth.watch` gives
an input a :class:`Watchdog`; its transitions (stale, back) are logged once each.

Every topic of the loop has one publisher in a cell (ONE_PUBLISHER: the plant's states, each
controller's commands, the supervisor's wrenches, the estimate, each with the node that may
publish it): twice a second the node looks at the publishers of those it takes. One of
another name (a controller or a replay started by hand: without DDS-Security anything on
the domain may publish), or two of the names allowed (the simulator and a driver), puts
the node in a fault naming them (:attr:`NodeHealth.contested`); its messages are refused
by :meth:`NodeHealth.in_order` while it lasts (nobody can tell whose is whose: rclpy gives no
message its writer), and ``on_contested`` runs (the plant stops the arms). Back to one,
the node says so and takes the topic again. A second publisher of the same node's name is
not told from the one a killed node left behind (DDS forgets it when its lease ends) and
is left to the starter, which refuses or fails a run beside one (bringup/starter/strangers.py). A
publisher whose node discovery has not named yet waits for its name.

Once a second (wall time) the node publishes ``/diagnostics`` (diagnostic_msgs/
DiagnosticArray, the ROS convention that rqt_robot_monitor and Foxglove show): one
DiagnosticStatus named after the node (its full name, without the root's slash:
``plant_simulator``, ``cell1/plant_simulator``), level ERROR while the node is in a fault (its
``fault``: the plant's protective stop) or an input is stale, WARN when
messages were rejected since the last report, else OK, with the counts as key-values.
Inputs are given by their names in the node (``leader/joint_states``); what it logs and
reports names them resolved (``/cell1/leader/joint_states``).
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from dualarm_control.exchange import INPUT_PARAMETERS
from dualarm_control.nodes.parameters import declare_all


def wall_timer(node, period: float, callback):
    """Return a timer of ``node`` on the steady clock: wall time with or without use_sim_time.

    The cell's timers (diagnostics, watchdogs, resends, the realtime plant's step) measure
    the machine's time; on the node's own clock with use_sim_time they would wait for a
    /clock that the plant only publishes once it steps.
    """
    from rclpy.clock import Clock, ClockType

    return node.create_timer(period, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))

DIAGNOSTICS_PERIOD = 1.0   # [s] wall time between /diagnostics messages
PUBLISHERS_PERIOD = 0.5    # [s] wall time between two counts of the inputs' publishers
# the loop's topics by their names in the cell, each with the nodes that may publish it: one
# of them at a time (the states: the simulator, or on a real cell its drivers' adapter)
DRIVERS = ('plant_simulator', 'ros2_control_adapter')
ONE_PUBLISHER = {
    'leader/joint_states': DRIVERS, 'follower/joint_states': DRIVERS,
    'leader/wrench': DRIVERS, 'follower/wrench': DRIVERS,
    'leader/effort_command': ('leader_position_controller',),
    'leader/joint_reference': ('leader_position_controller',),
    'leader/tracking': ('leader_position_controller',),
    'follower/effort_command': ('follower_force_controller',),
    'follower/compensation_wrench': ('compensation_supervisor',),
    'leader/feedforward_wrench': ('compensation_supervisor',),
    'compensation/status': ('compensation_supervisor',),
    'load_estimate': ('load_estimator',),
}
RESTART_AFTER = 10         # non-decreasing stamps in a row behind the newest: a new run
HARDWARE_ID = 'dualarm_cell'
class Watchdog:
    """An input that must come at least every ``timeout`` seconds of wall time."""

    def __init__(self, name: str, timeout: float, action: str) -> None:
        """Watch input ``name``; ``action``: what the node does while it is stale (logged)."""
        self.name, self.timeout, self.action = name, timeout, action
        self.last: float | None = None        # wall time of the last message; None: never
        self.stale = False
        self.transitions = 0

    def feed(self) -> None:
        """Note that the input came now."""
        self.last = time.monotonic()

    def age(self) -> float:
        """Seconds since the last message (inf before the first)."""
        return float('inf') if self.last is None else time.monotonic() - self.last

    def update(self, armed: bool = True) -> bool | None:
        """Re-evaluate; return True when it just went stale, False when it just came back.

        ``armed``: whether silence counts now (e.g. while the inputs it goes with come);
        unarmed, nothing changes.
        """
        if not armed:
            return None
        stale = self.age() > self.timeout
        if stale == self.stale:
            return None
        self.stale = stale
        self.transitions += 1
        return stale


class NodeHealth:
    """Counters, stamp order and watchdogs of one node, and its /diagnostics."""

    def __init__(self, node, period: float = DIAGNOSTICS_PERIOD) -> None:
        """Publish /diagnostics every ``period`` wall seconds from ``node``."""
        self._node = node
        self.rejected: dict[str, int] = {}
        self.reasons: dict[str, str] = {}
        self._reported = 0
        self._newest: dict[str, int] = {}
        self._behind: dict[str, list[int]] = {}     # rising stamps behind the newest
        self.watchdogs: dict[str, Watchdog] = {}
        self.extra = None          # a function returning more key-values (dict) for the node
        self.on_restart = None     # called when time starts again at 0
        self.fault: str | None = None   # a fault the node is in (ERROR until cleared)
        self.waiting: str | None = None  # what the node waits for (WARN until cleared)
        self.restarts = 0
        self._group_timers = []    # of watch_together
        self._resolved: dict[str, str] = {}   # input name -> its name in the graph
        # an input of ONE_PUBLISHER with more publishers (resolved) -> their full names
        self.contested: dict[str, list[str]] = {}
        self.on_contested = None   # called with (resolved topic, publishers) when one is
        self._counted: dict[str, int] = {}     # each input's publishers at the last look
        self._unnamed: set[str] = set()        # inputs with a publisher not named yet
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._timer = wall_timer(node, period, self.publish)
        # declared here, unless the node's table (cell_parameters.control_node_parameters) had it
        if not node.has_parameter('one_publisher'):
            declare_all(node, INPUT_PARAMETERS)
        if node.get_parameter('one_publisher').value:
            self._publishers_timer = wall_timer(node, PUBLISHERS_PERIOD,
                                                self.count_publishers)

    @property
    def rejected_total(self) -> int:
        """Messages rejected since the start, all topics."""
        return sum(self.rejected.values())

    def resolved(self, name: str) -> str:
        """Return an input's name as the graph knows it: a topic resolved in the node.

        A name with a space is not a topic ('the step'): as it is.
        """
        resolved = self._resolved.get(name)
        if resolved is None:
            resolved = self._resolved[name] = (
                name if ' ' in name else self._node.resolve_topic_name(name))
        return resolved

    def reject(self, topic: str, reason: str) -> None:
        """Count a rejected message of ``topic`` and warn (throttled per topic)."""
        topic = self.resolved(topic)
        self.rejected[topic] = self.rejected.get(topic, 0) + 1
        self.reasons[topic] = reason
        self._node.get_logger().warning(f'{topic} rejected: {reason}',
                                        throttle_duration_sec=1.0)

    def in_order(self, topic: str, stamp_ns: int) -> bool:
        """Accept a stamp not older than the newest of ``topic``; reject (False) one that is.

        While ``topic`` has more publishers than the cell's one, reject every message.
        """
        if self.contested and self.resolved(topic) in self.contested:
            self.reject(topic, self._contest_text(self.resolved(topic)))
            return False
        newest = self._newest.get(topic)
        if newest is not None and stamp_ns < newest:
            behind = self._behind.setdefault(topic, [])
            behind[:] = behind if behind and stamp_ns >= behind[-1] else []
            behind.append(stamp_ns)
            if len(behind) < RESTART_AFTER:
                self.reject(topic, f'stamp {stamp_ns * 1e-9:.9f} s is older than the newest '
                            f'accepted, {newest * 1e-9:.9f} s')
                return False
            self.restarts += 1
            self._node.get_logger().warning(
                f'{self.resolved(topic)}: time started again at {behind[0] * 1e-9:.3f} s after '
                f'{newest * 1e-9:.3f} s (a restarted plant): a new run, what was kept of the '
                'old one is dropped')
            self._newest.clear()
            self._behind.clear()
            if self.on_restart is not None:
                self.on_restart()
        self._behind.pop(topic, None)
        self._newest[topic] = stamp_ns
        return True

    def count_publishers(self) -> None:
        """Look at the publishers of every ONE_PUBLISHER input (the timer calls it)."""
        node = self._node
        logger = node.get_logger()
        for topic in {subscription.topic_name for subscription in node.subscriptions}:
            allowed = ONE_PUBLISHER.get(self._cell_name(topic))
            if allowed is None:
                continue
            # the names only when the count moved or one was not named yet: 8 against 40 us
            count = node.count_publishers(topic)
            if count == self._counted.get(topic) and topic not in self._unnamed:
                continue
            self._counted[topic] = count
            publishers = sorted(endpoint_node(info)
                                for info in node.get_publishers_info_by_topic(topic))
            if UNNAMED in publishers:
                self._unnamed.add(topic)
            else:
                self._unnamed.discard(topic)
            if not strangers_among(publishers, allowed):
                if self.contested.pop(topic, None) is not None:
                    logger.info(f'{topic}: one publisher again; its messages are taken')
                continue
            if self.contested.get(topic) == publishers:
                continue
            self.contested[topic] = publishers
            logger.error(f'{self._contest_text(topic)}: its messages are refused')
            if self.on_contested is not None:
                self.on_contested(topic, publishers)

    def _cell_name(self, topic: str) -> str:
        """Return a resolved topic's name in the cell (without the node's namespace)."""
        namespace = self._node.get_namespace().rstrip('/') + '/'
        return topic[len(namespace):] if topic.startswith(namespace) else topic.lstrip('/')

    def _contest_text(self, topic: str) -> str:
        publishers = self.contested[topic]
        return f"publishers of {topic}, where the cell has one: {', '.join(publishers)}"

    def forget_order(self) -> None:
        """Accept any stamp again (the plant was reset, a bag loops)."""
        self._newest.clear()

    def watch(self, name: str, timeout: float, action: str) -> Watchdog:
        """Give input ``name`` a watchdog of ``timeout`` wall seconds."""
        watchdog = self.watchdogs[name] = Watchdog(self.resolved(name), timeout, action)
        return watchdog

    def watch_together(self, names, timeout: float, action: str) -> None:
        """Watch inputs that all come every step: checked on a timer, armed while any comes.

        A paused cell (none comes) stales none of them; one silent among the others does.
        """
        names = list(names)
        group = [self.watch(name, timeout, action) for name in names]

        def check_group() -> None:
            armed = any(w.age() <= w.timeout for w in group)
            for name in names:
                self.check(name, armed)

        self._group_timers.append(wall_timer(self._node, min(0.1, timeout / 2), check_group))

    def check(self, name: str, armed: bool = True) -> bool:
        """Update one watchdog, log its transition; return whether it is stale now."""
        watchdog = self.watchdogs[name]
        change = watchdog.update(armed)
        logger = self._node.get_logger()
        if change is True:
            logger.error(f'{watchdog.name}: nothing for {watchdog.age():.2f} s (timeout '
                         f'{watchdog.timeout:g} s): {watchdog.action}')
        elif change is False:
            logger.info(f'{watchdog.name}: back after a stale period; normal operation')
        return watchdog.stale

    def status(self) -> DiagnosticStatus:
        """Return this node's DiagnosticStatus now."""
        stale = [w.name for w in self.watchdogs.values() if w.stale]
        new = self.rejected_total - self._reported
        status = DiagnosticStatus(name=self._node.get_fully_qualified_name().lstrip('/'),
                                  hardware_id=HARDWARE_ID)
        if self.fault is not None:
            # and who contests an input now (a stop names those seen when it came)
            contests = [self._contest_text(t) for t in sorted(self.contested)]
            status.level = DiagnosticStatus.ERROR
            status.message = '; '.join([self.fault] + [c for c in contests
                                                       if c not in self.fault])
        elif self.contested:
            status.level = DiagnosticStatus.ERROR
            status.message = '; '.join(self._contest_text(t) for t in sorted(self.contested))
        elif stale:
            status.level = DiagnosticStatus.ERROR
            status.message = 'stale input: ' + ', '.join(stale)
        elif new:
            status.level = DiagnosticStatus.WARN
            status.message = f'{new} messages rejected in the last period'
        elif self.waiting is not None:
            status.level = DiagnosticStatus.WARN
            status.message = f'waiting for {self.waiting}'
        else:
            status.level = DiagnosticStatus.OK
            status.message = 'ok'
        values = [KeyValue(key='rejected_total', value=str(self.rejected_total))]
        values += [KeyValue(key=f'rejected {topic}', value=f'{count} ({self.reasons[topic]})')
                   for topic, count in sorted(self.rejected.items())]
        values += [KeyValue(key=f'watchdog {w.name}',
                            value=f"{'stale' if w.stale else 'ok'}, age {w.age():.3f} s, "
                                  f'timeout {w.timeout:g} s')
                   for w in self.watchdogs.values()]
        if self.extra is not None:
            values += [KeyValue(key=str(k), value=str(v)) for k, v in self.extra().items()]
        status.values = values
        return status

    def publish(self) -> None:
        """Publish /diagnostics (the timer calls it)."""
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.status = [self.status()]
        self._pub.publish(msg)
        self._reported = self.rejected_total


UNNAMED = 'a node not named yet (still being discovered)'


def strangers_among(publishers: list[str], allowed: tuple[str, ...]) -> bool:
    """Whether a topic's publishers (full names) are more than its one allowed publisher.

    A named one not ``allowed``, or two of the ``allowed`` names; not a second of the same
    name (a killed node's, until DDS forgets it), nor one not named yet.
    """
    names = {p.rsplit('/', 1)[-1] for p in publishers if p != UNNAMED}
    return bool(names - set(allowed)) or len(names & set(allowed)) > 1


def endpoint_node(endpoint) -> str:
    """Return an endpoint's node's full name, or UNNAMED (discovery may know it first)."""
    if endpoint.node_name == '_NODE_NAME_UNKNOWN_':
        return UNNAMED
    return f"{endpoint.node_namespace.rstrip('/')}/{endpoint.node_name}"


def log_function(logger):
    """Return a ``(level, text)`` function on ``logger`` for the core: 'info' or 'warning'.

    rclpy fixes a call site's severity at its first call, so each severity has its own site.
    """
    def log(level: str, text: str) -> None:
        if level == 'warning':
            logger.warning(text)
        else:
            logger.info(text)
    return log
