"""The composed cell's intra-process bus, over real rclpy nodes of one context.

What it must keep from DDS: every message, in order, to every subscription of the process
(raw ones get the CDR bytes); KEEP_LAST depth; latched topics and subscriptions outside the
given nodes still served over DDS; and what it changes: no DDS reception in the process,
an outside publisher on a taken-over topic named; what the nodes create later taken over
as it is created. The whole cell composed gives the run the processes give, to the bit:
tests/scripts/test_run_cell.py.
"""

import time

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from ros_graph import graph_context, graph_nodes
from std_msgs.msg import Float64, String

from dualarm_control.transport.intra_process import IntraProcessBus
from dualarm_control.transport.runner import make_executor

RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture
def context():
    """An rclpy context on a private domain, with the starter's DDS set-up (loopback UDP)."""
    with graph_context() as context:
        yield context


def spin_until(executor, bus, done, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < deadline, 'timed out'
        if bus.pending:
            bus.drain(0.01)
        executor.spin_once(timeout_sec=0.01)


def test_messages_go_in_order_by_reference_and_raw_as_bytes(context):
    with graph_nodes(context, 'talker', 'listener') as (talker, listener):
        got, raw = [], []
        listener.create_subscription(Float64, '/x', got.append, RELIABLE)
        listener.create_subscription(Float64, '/x', raw.append, RELIABLE, raw=True)
        publisher = talker.create_publisher(Float64, '/x', RELIABLE)
        bus = IntraProcessBus()
        assert bus.take_over([talker, listener]) == ['/x']
        assert list(listener.subscriptions) == []          # no DDS reader left for /x
        sent = [Float64(data=float(k)) for k in range(20)]
        for msg in sent:
            publisher.publish(msg)
        assert bus.pending and got == []                   # delivered by drain, not publish
        assert bus.drain(1.0) == 40 and not bus.pending
        assert all(a is b for a, b in zip(got, sent, strict=True))
        assert all(type(data) is bytes for data in raw)     # the codec's CDR (transport/cdr.py)
        assert [deserialize_message(data, Float64) for data in raw] == sent
        assert publisher.get_subscription_count() == 2     # the two taken over, no DDS one


def test_callbacks_that_publish_are_served_in_order_and_drain_keeps_its_budget(context):
    with graph_nodes(context, 'ping', 'pong') as (ping, pong):
        to_pong = ping.create_publisher(Float64, '/ping', RELIABLE)
        to_ping = pong.create_publisher(Float64, '/pong', RELIABLE)
        seen = []

        def bounce(msg, publisher):
            seen.append(msg.data)
            publisher.publish(Float64(data=msg.data + 1.0))

        pong.create_subscription(Float64, '/ping', lambda m: bounce(m, to_ping), RELIABLE)
        ping.create_subscription(Float64, '/pong', lambda m: bounce(m, to_pong), RELIABLE)
        bus = IntraProcessBus()
        assert bus.take_over([ping, pong]) == ['/ping', '/pong']
        to_pong.publish(Float64(data=0.0))
        start = time.monotonic()
        delivered = bus.drain(0.02)                        # an endless exchange: cut short
        assert time.monotonic() - start < 1.0 and bus.pending
        assert seen == [float(k) for k in range(delivered)]


def test_what_the_nodes_create_later_joins_the_bus(context):
    # a recorder subscribes to each topic it discovers: over DDS it fell behind and lost
    with graph_nodes(context, 'talker', 'listener', 'recorder') as (talker, listener, recorder):
        got, recorded, late_topic = [], [], []
        listener.create_subscription(Float64, '/x', got.append, RELIABLE)
        publisher = talker.create_publisher(Float64, '/x', RELIABLE)
        lonely = talker.create_publisher(Float64, '/only_published', RELIABLE)
        bus = IntraProcessBus()
        assert bus.take_over([talker, listener, recorder]) == ['/x']
        recorder.create_subscription(Float64, '/x', recorded.append, RELIABLE, raw=True)
        recorder.create_subscription(Float64, '/only_published', late_topic.append, RELIABLE)
        second = talker.create_publisher(Float64, '/x', RELIABLE)
        assert sorted(bus.topics) == ['/only_published', '/x']
        assert list(recorder.subscriptions) == []          # no DDS reader left
        assert publisher.get_subscription_count() == 2 and lonely.get_subscription_count() == 1
        sent = [Float64(data=float(k)) for k in range(10)]
        for k, msg in enumerate(sent):
            (publisher if k % 2 else second).publish(msg)
            lonely.publish(msg)
        assert bus.drain(1.0) == 30
        assert [m.data for m in got] == [m.data for m in late_topic] == list(range(10))
        assert [deserialize_message(data, Float64) for data in recorded] == sent


def test_a_slow_reader_keeps_its_depth_of_newest_messages(context):
    with graph_nodes(context, 'talker', 'listener') as (talker, listener):
        got = []
        listener.create_subscription(Float64, '/x', got.append, 5)
        publisher = talker.create_publisher(Float64, '/x', 5)
        bus = IntraProcessBus()
        bus.take_over([talker, listener])
        for k in range(12):
            publisher.publish(Float64(data=float(k)))
        bus.drain(1.0)
        assert [m.data for m in got] == [7.0, 8.0, 9.0, 10.0, 11.0]
        assert bus.dropped == 7


def test_latched_topics_and_readers_outside_stay_on_dds(context):
    executor = make_executor(context=context)
    with graph_nodes(context, 'talker', 'listener', 'outsider') as (talker, listener, outsider):
        for node in (talker, listener, outsider):
            executor.add_node(node)
        latched_got, local, outside = [], [], []
        listener.create_subscription(String, '/status', latched_got.append, LATCHED)
        listener.create_subscription(Float64, '/x', local.append, RELIABLE)
        status = talker.create_publisher(String, '/status', LATCHED)
        publisher = talker.create_publisher(Float64, '/x', RELIABLE)
        bus = IntraProcessBus()
        assert bus.take_over([talker, listener]) == ['/x']
        status.publish(String(data='up'))
        spin_until(executor, bus, lambda: latched_got)
        assert latched_got[0].data == 'up'                 # over DDS, latched
        # a reader created afterwards is not taken over: the publisher serves it over DDS
        outsider.create_subscription(Float64, '/x', outside.append, RELIABLE)
        spin_until(executor, bus, lambda: publisher.get_subscription_count() == 2)
        time.sleep(0.2)                                    # the writer matches it too
        for k in range(10):
            publisher.publish(Float64(data=float(k)))
        spin_until(executor, bus, lambda: len(outside) == 10 and len(local) == 10)
        assert [m.data for m in outside] == [m.data for m in local] == [float(k)
                                                                      for k in range(10)]
        for node in (talker, listener, outsider):
            executor.remove_node(node)


def test_a_publisher_outside_a_taken_over_topic_is_named(context):
    executor = make_executor(context=context)
    with graph_nodes(context, 'talker', 'listener', 'intruder') as (talker, listener, intruder):
        executor.add_node(listener)
        got = []
        listener.create_subscription(Float64, '/x', got.append, RELIABLE)
        talker.create_publisher(Float64, '/x', RELIABLE)
        bus = IntraProcessBus()
        bus.take_over([talker, listener])
        assert bus.outside_publishers([listener]) == {}
        other = intruder.create_publisher(Float64, '/x', RELIABLE)
        spin_until(executor, bus, lambda: bus.outside_publishers([listener]) == {'/x': 1})
        other.publish(Float64(data=1.0))
        executor.spin_once(timeout_sec=0.2)
        assert got == []                                   # not heard: the cell is closed
        executor.remove_node(listener)
