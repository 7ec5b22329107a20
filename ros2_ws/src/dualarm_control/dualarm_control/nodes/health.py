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

from dualarm_control.config import ParameterSpec


def wall_timer(node, period: float, callback):
    """Return a timer of ``node`` on the steady clock: wall time with or without use_sim_time.

    The cell's timers (diagnostics, watchdogs, resends, the realtime plant's step) measure
    the machine's time; on the node's own clock with use_sim_time they would wait for a
    /clock that the plant only publishes once it steps.
    """
    from rclpy.clock import Clock, ClockType

    return node.create_timer(period, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))

DIAGNOSTICS_PERIOD = 1.0   # [s] wall time between /diagnostics messages
RESTART_AFTER = 10         # non-decreasing stamps in a row behind the newest: a new run
HARDWARE_ID = 'dualarm_cell'
# the watchdog setting of a node whose inputs all come every step
WATCHDOG_PARAMETERS = (
    ParameterSpec('input_timeout', 0.5,
                  'an input silent this long (wall time) while the others come is stale [s]',
                  1e-3, 1e3),
)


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
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._timer = wall_timer(node, period, self.publish)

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
        """Accept a stamp not older than the newest of ``topic``; reject (False) one that is."""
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
            status.level = DiagnosticStatus.ERROR
            status.message = self.fault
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
