"""Intra-process delivery for a composed cell: messages between its nodes without DDS.

rclpy, unlike rclcpp, has no intra-process communication: a message published to a
subscription of the same process is converted to C, serialized, passed through Fast DDS,
taken, deserialized and converted back to Python, and each one costs a turn of the
executor. In a composed cell (every node in one process, ``run_cell.py --composed``) that
is most of a step's cost; what the bus buys is measured by
``scripts/bench_infrastructure.py`` (docs/performance.md; off: DUALARM_INTRA_PROCESS=off).

:class:`IntraProcessBus` takes over the topics that have a publisher and a subscription
among the given nodes, as rclcpp's intra-process manager does:

- each message published on such a topic is queued, as it is (by reference, no copy), for
  every subscription of the process on it; :meth:`IntraProcessBus.drain`, called from the
  process's spin loop, calls their callbacks in publishing order. So a node must not change
  a message after publishing it: the cell's nodes build a new one each time;
- a raw subscription (a recorder's) gets the message serialized, once per message (by
  :mod:`cdr` where it has a codec); one that :func:`cdr_endpoints.install` made raw for
  DDS gets the message itself, as its node's callback was written to;
- each subscription keeps at most its QoS depth of messages not yet delivered (KEEP_LAST:
  the oldest is dropped, as DDS would);
- a subscription or publisher one of these nodes creates later (a recorder subscribes to
  each topic it discovers) is taken over as it is created, on the same terms, so that an
  in-process recorder gets every message (over DDS it would get one per turn of the
  executor, fall behind by more than its depth and lose the oldest);
- the publisher still publishes to DDS when a subscription outside these nodes matches it
  (a recorder or a viewer in another process, or in a node not given here); its
  ``get_subscription_count()`` counts both. The DDS count is asked at most every
  MATCH_CHECK_PERIOD (asking is a call into DDS, too dear for every publish): a reader that
  appears is served within that (volatile: it could not have the earlier messages anyway);
- only topics whose every endpoint here is volatile are taken over: a latched topic stays
  on DDS, so that a late subscriber still gets its last message;
- the subscriptions taken over no longer listen to DDS: a publisher outside the process on
  such a topic (a second plant or controller of the same arm) is not heard. The composed
  cell is closed on its loop topics; :meth:`IntraProcessBus.outside_publishers` names the
  topics where one appeared.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
import math
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.subscription import Subscription

from dualarm_control.transport import cdr, cdr_endpoints

CHECK_EVERY = 16    # deliveries between two looks at the clock in drain()
MATCH_CHECK_PERIOD = 0.05   # [s] wall time between two looks at a publisher's DDS readers


@dataclass
class _Sink:
    """One subscription taken over: its callback and its undelivered messages."""

    callback: Callable
    raw: bool
    queue: deque = field(default_factory=deque)    # (sequence number, message)


@dataclass
class _Topic:
    """A topic taken over: its message type, its sinks and its publishers here."""

    msg_type: type
    sinks: list[_Sink] = field(default_factory=list)
    publishers: int = 0


def _common_type(endpoints) -> type | None:
    """Return the type of endpoints the bus may serve together, else None (DDS keeps them).

    They must share one type and be volatile (a latched topic stays on DDS), and each
    subscription must take the message alone.
    """
    types = {endpoint.msg_type for endpoint in endpoints}
    if len(types) != 1 or any(
            e.qos_profile.durability != DurabilityPolicy.VOLATILE
            or isinstance(e, Subscription)
            and e._callback_type != Subscription.CallbackType.MessageOnly
            for e in endpoints):
        return None
    return types.pop()


class IntraProcessBus:
    """Delivers the messages between nodes of one process (see the module's docstring)."""

    def __init__(self) -> None:
        self._queue: deque = deque()      # (sequence number, sink) in publishing order
        self._sequence = 0
        self.topics: dict[str, _Topic] = {}
        self.dropped = 0
        self._nodes: list[Node] = []

    @property
    def pending(self) -> bool:
        """Whether messages wait for delivery."""
        return bool(self._queue)

    def take_over(self, nodes: Iterable[Node]) -> list[str]:
        """Take over every topic with a publisher and a subscription among ``nodes``.

        Call once, after the nodes made their publishers and subscriptions and before any
        message is published; what they create later is taken over as it is created.
        Returns the topics taken over now, sorted.
        """
        self._nodes = nodes = list(nodes)
        publishers: dict[str, list] = {}
        subscriptions: dict[str, list[tuple[Node, Subscription]]] = {}
        for node in nodes:
            for publisher in node.publishers:
                publishers.setdefault(publisher.topic_name, []).append(publisher)
            for subscription in node.subscriptions:
                subscriptions.setdefault(subscription.topic_name, []).append(
                    (node, subscription))
        taken = [name for name in sorted(set(publishers) & set(subscriptions))
                 if self._take(name, publishers[name], subscriptions[name])]
        for node in nodes:
            self._adopt_later(node)
        return taken

    def _take(self, name: str, publishers: list, subscriptions: list) -> bool:
        """Take over topic ``name`` with these endpoints if every one may be; say if so."""
        msg_type = _common_type(publishers + [s for _, s in subscriptions])
        if msg_type is None or name in self.topics:
            return False                    # stays on DDS
        topic = _Topic(msg_type)
        self.topics[name] = topic
        for node, subscription in subscriptions:
            self._add_sink(topic, node, subscription)
        for publisher in publishers:
            self._wrap(publisher, topic)
        return True

    @staticmethod
    def _add_sink(topic: _Topic, node: Node, subscription: Subscription) -> None:
        depth = subscription.qos_profile.depth or None
        typed = cdr_endpoints.typed_callback(subscription)     # made raw for DDS by install
        topic.sinks.append(_Sink(typed, False, deque(maxlen=depth)) if typed is not None
                           else _Sink(subscription.callback, bool(subscription.raw),
                                      deque(maxlen=depth)))
        node.destroy_subscription(subscription)

    def _adopt_later(self, node: Node) -> None:
        """Make ``node``'s later subscriptions and publishers join the bus where they may."""
        create_subscription, create_publisher = node.create_subscription, node.create_publisher

        def subscription_made(*args, **kwargs):
            subscription = create_subscription(*args, **kwargs)
            name, topic = subscription.topic_name, self.topics.get(subscription.topic_name)
            if topic is None:
                publishers = [p for n in self._nodes for p in n.publishers
                              if p.topic_name == name]
                if publishers:
                    self._take(name, publishers, [(node, subscription)])
            elif _common_type([subscription]) is topic.msg_type:
                self._add_sink(topic, node, subscription)
            return subscription

        def publisher_made(*args, **kwargs):
            publisher = create_publisher(*args, **kwargs)
            topic = self.topics.get(publisher.topic_name)
            if topic is not None and _common_type([publisher]) is topic.msg_type:
                self._wrap(publisher, topic)
            return publisher

        node.create_subscription, node.create_publisher = subscription_made, publisher_made

    def _wrap(self, publisher, topic: _Topic) -> None:
        """Make ``publisher`` deliver to the topic's sinks, and to DDS when heard there."""
        publish, dds_matched = publisher.publish, publisher.get_subscription_count
        sinks, queue, msg_type = topic.sinks, self._queue, topic.msg_type
        topic.publishers += 1
        matched = [-math.inf, 0]       # when DDS was last asked, and its count then

        def dds_count() -> int:
            now = time.monotonic()
            if now - matched[0] >= MATCH_CHECK_PERIOD:
                matched[0], matched[1] = now, dds_matched()
            return matched[1]

        def local_publish(msg) -> None:
            if isinstance(msg, bytes):
                data, msg = msg, cdr.deserialize(msg, msg_type)
            elif isinstance(msg, msg_type):
                data = None
            else:
                raise TypeError(f'expected {msg_type}, got {type(msg)}')
            for sink in sinks:
                if sink.raw and data is None:
                    data = cdr.serialize(msg)
                self._sequence += 1
                if sink.queue.maxlen is not None and len(sink.queue) == sink.queue.maxlen:
                    self.dropped += 1
                sink.queue.append((self._sequence, data if sink.raw else msg))
                queue.append((self._sequence, sink))
            if dds_count():
                publish(data if data is not None else msg)

        def subscription_count() -> int:
            return len(sinks) + dds_count()

        publisher.publish = local_publish
        publisher.get_subscription_count = subscription_count

    def drain(self, budget: float) -> int:
        """Deliver queued messages for about ``budget`` s at most (and at least one).

        Messages published by the callbacks meanwhile are delivered too, in order. Returns
        how many were delivered. A callback's exception propagates, as from an executor.
        """
        queue = self._queue
        deadline = time.monotonic() + budget
        count = 0
        while queue:
            sequence, sink = queue.popleft()
            if not sink.queue or sink.queue[0][0] != sequence:
                continue                        # dropped: a newer message took its place
            sink.callback(sink.queue.popleft()[1])
            count += 1
            if count % CHECK_EVERY == 0 and time.monotonic() > deadline:
                break
        return count

    def outside_publishers(self, nodes: Iterable[Node]) -> dict[str, int]:
        """Return the taken-over topics with publishers outside this process, and how many.

        ``nodes``: any node of this process (for its view of the ROS graph).
        """
        node = next(iter(nodes))
        return {name: count - topic.publishers for name, topic in self.topics.items()
                if (count := node.count_publishers(name)) > topic.publishers}
