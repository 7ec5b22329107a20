"""The Python CDR codecs give what rclpy's serialization gives, both ways, for any message.

For every message type the cell sends (hypothesis draws messages of each: strings of any
length and script, sequences from empty up, numbers at their types' extremes), rclpy's bytes
decode to the equal message with values of the same Python types, and the codec's bytes
deserialize in rclpy to the equal message; types the generator does not cover have no
codec; other encodings and broken bytes go to rclpy. Then the nodes' side: install() over
real DDS, typed and raw endpoints talking to each other both ways, DUALARM_CDR=rclpy
turning it off, and the intra-process bus giving a subscription made raw its messages
themselves. The cell over five processes runs on these codecs and gives the composed run
to the bit (tests/scripts/test_run_cell.py).
"""

import array
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from rcl_interfaces.msg import ParameterEvent
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from ros_graph import graph_context, graph_nodes
from rosgraph_msgs.msg import Clock
from rosidl_parser.definition import (
    AbstractNestedType,
    AbstractString,
    Array,
    BoundedSequence,
    NamespacedType,
)
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from dualarm_control.transport import cdr, cdr_endpoints
from dualarm_control.transport.intra_process import IntraProcessBus
from dualarm_control.transport.runner import make_executor
from dualarm_msgs.msg import CompensationStatus, LeaderTracking, LoadEstimate

CELL_TYPES = [JointState, WrenchStamped, LeaderTracking, CompensationStatus, LoadEstimate,
              String, Clock, PoseStamped, TwistStamped, Time]
RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)

_INTEGERS = {'int8': 8, 'int16': 16, 'int32': 32, 'int64': 64}
# no NUL in a ROS string (a C string on the other side); any other character
_TEXT = st.text(st.characters(exclude_characters='\x00', codec='utf-8'), max_size=12)


def _element(element):
    if isinstance(element, AbstractString):
        return _TEXT
    name = element.typename
    if name == 'boolean':
        return st.booleans()
    if name == 'double':
        return st.floats(allow_nan=False)
    if name == 'float':
        return st.floats(allow_nan=False, width=32)
    bits = int(name.lstrip('uint'))
    if name.startswith('u'):
        return st.integers(0, 2 ** bits - 1)
    return st.integers(-2 ** (bits - 1), 2 ** (bits - 1) - 1)


@st.composite
def messages(draw, msg_type):
    """Draw a ``msg_type`` with every field drawn (nested messages recursively)."""
    msg = msg_type()
    for name, slot_type in zip(msg_type.get_fields_and_field_types(), msg_type.SLOT_TYPES,
                               strict=True):
        if isinstance(slot_type, NamespacedType):
            setattr(msg, name, draw(messages(type(getattr(msg, name)))))
        elif isinstance(slot_type, AbstractNestedType):
            values = _element(slot_type.value_type)
            if isinstance(slot_type, Array):
                size = slot_type.size
                setattr(msg, name, draw(st.lists(values, min_size=size, max_size=size)))
            else:
                most = slot_type.maximum_size if isinstance(slot_type, BoundedSequence) else 9
                setattr(msg, name, draw(st.lists(values, max_size=most)))
        else:
            setattr(msg, name, draw(_element(slot_type)))
    return msg


def same_python_types(a, b) -> bool:
    """Whether two messages hold values of the same Python types, field by field."""
    for name in type(a).get_fields_and_field_types():
        x, y = getattr(a, name), getattr(b, name)
        if type(x) is not type(y):
            return False
        if isinstance(x, array.array) and x.typecode != y.typecode:
            return False
        if isinstance(x, np.ndarray) and x.dtype != y.dtype:
            return False
        if isinstance(x, list) and [type(v) for v in x] != [type(v) for v in y]:
            return False
        if hasattr(x, 'get_fields_and_field_types') and not same_python_types(x, y):
            return False
    return True


@pytest.mark.parametrize('msg_type', CELL_TYPES, ids=lambda t: t.__name__)
def test_every_type_the_cell_sends_has_a_codec(msg_type):
    assert cdr.codec_for(msg_type) is not None


@pytest.mark.parametrize('msg_type', CELL_TYPES, ids=lambda t: t.__name__)
@settings(max_examples=150, deadline=None, derandomize=True)
@given(data=st.data())
def test_the_codec_and_rclpy_read_each_other(msg_type, data):
    msg = data.draw(messages(msg_type))
    codec = cdr.codec_for(msg_type)
    decoded = codec.decode(serialize_message(msg))
    assert decoded == msg and same_python_types(decoded, deserialize_message(
        serialize_message(msg), msg_type))
    assert deserialize_message(codec.encode(msg), msg_type) == msg
    assert codec.decode(codec.encode(msg)) == msg


def test_a_field_moves_the_next_one_by_its_alignment():
    # an 8-byte value after a sequence count lands 4 or 8 bytes on, as the strings before
    # it fall; an empty sequence of doubles adds no padding
    for frame in ('', 'a', 'ab', 'abc', 'abcd', 'abcde'):
        for position in ([], [1.5], [1.5, -2.0]):
            msg = JointState(name=['j'] * len(frame), position=position, effort=[3.0])
            msg.header.frame_id = frame
            codec = cdr.codec_for(JointState)
            assert codec.decode(serialize_message(msg)) == msg
            assert deserialize_message(codec.encode(msg), JointState) == msg


def test_types_not_covered_stay_on_rclpy():
    for msg_type in (DiagnosticArray, ParameterEvent):      # sequences of messages
        assert cdr.codec_for(msg_type) is None
        msg = msg_type()
        assert cdr.deserialize(cdr.serialize(msg), msg_type) == msg


def test_other_encodings_and_broken_bytes_go_to_rclpy():
    codec = cdr.codec_for(String)
    big_endian = b'\x00\x00\x00\x00' + (4).to_bytes(4, 'big') + b'abc\x00'
    assert codec.decode(big_endian) == deserialize_message(big_endian, String) == \
        String(data='abc')
    truncated = serialize_message(JointState(name=['a', 'b'], position=[1.0, 2.0]))[:30]
    with pytest.raises(Exception) as from_rclpy:
        deserialize_message(truncated, JointState)
    with pytest.raises(type(from_rclpy.value)):
        cdr.codec_for(JointState).decode(truncated)


def test_a_fixed_array_of_the_wrong_size_is_refused():
    msg = LoadEstimate()
    msg._inertia = np.zeros(8)           # past the property's check
    with pytest.raises(ValueError, match='9 values'):
        cdr.codec_for(LoadEstimate).encode(msg)


# --- the nodes' endpoints over real DDS -------------------------------------------------
@pytest.fixture
def context():
    """An rclpy context on a private domain, with the starter's DDS set-up (loopback UDP)."""
    with graph_context() as context:
        yield context


def spin_until(executor, done, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < deadline, 'timed out'
        executor.spin_once(timeout_sec=0.01)


def joint_states(count):
    return [JointState(name=['leader_joint_1', 'leader_joint_2'], position=[0.1 * k, 2.0],
                       velocity=[], effort=[float(k)]) for k in range(count)]


def test_installed_and_plain_endpoints_talk_both_ways_over_dds(context, monkeypatch):
    monkeypatch.delenv(cdr_endpoints.CDR_VARIABLE, raising=False)
    with graph_nodes(context, 'fast', 'plain') as (fast, plain):
        got_fast, got_plain = [], []
        fast.create_subscription(JointState, '/to_fast', got_fast.append, RELIABLE)
        to_plain = fast.create_publisher(JointState, '/to_plain', RELIABLE)
        plain.create_subscription(JointState, '/to_plain', got_plain.append, RELIABLE)
        to_fast = plain.create_publisher(JointState, '/to_fast', RELIABLE)
        assert cdr_endpoints.install(fast) == ['/to_fast', '/to_plain']
        assert [s.raw for s in fast.subscriptions] == [True]
        executor = make_executor(context=context)
        for node in (fast, plain):
            executor.add_node(node)
        spin_until(executor, lambda: to_plain.get_subscription_count() == 1
                   and to_fast.get_subscription_count() == 1)
        sent = joint_states(20)
        for msg in sent:
            to_plain.publish(msg)
            to_fast.publish(msg)
        to_plain.publish(serialize_message(sent[0]))      # bytes still go as they are
        spin_until(executor, lambda: len(got_fast) == 20 and len(got_plain) == 21)
        assert got_fast == sent and got_plain == sent + sent[:1]
        assert all(type(m) is JointState for m in got_fast)
        executor.shutdown()


def test_broken_bytes_are_dropped_with_an_error_and_the_node_goes_on(context, monkeypatch):
    # a typed rclpy subscription drops them silently; the codec's fallback to rclpy raises,
    # which from a callback would end the node's spin
    monkeypatch.delenv(cdr_endpoints.CDR_VARIABLE, raising=False)
    with graph_nodes(context, 'fast', 'writer') as (fast, writer):
        got = []
        fast.create_subscription(JointState, '/x', got.append, RELIABLE)
        publisher = writer.create_publisher(JointState, '/x', RELIABLE)
        assert cdr_endpoints.install(fast) == ['/x']
        logged = []
        monkeypatch.setattr(type(fast.get_logger()), 'error',
                            lambda self, text, **kwargs: logged.append(text))
        executor = make_executor(context=context)
        for node in (fast, writer):
            executor.add_node(node)
        spin_until(executor, lambda: publisher.get_subscription_count() == 1)
        publisher.publish(b'\x00\x01\x00\x00\xff\xff\xff\x7f')     # a huge string length
        sent = joint_states(1)[0]
        publisher.publish(sent)
        spin_until(executor, lambda: len(got) == 1)
        assert got == [sent]
        assert len(logged) == 1 and '/x: dropped 8 bytes that are no JointState' in logged[0]
        executor.shutdown()


def test_dualarm_cdr_rclpy_leaves_the_endpoints_to_rclpy(context, monkeypatch):
    with graph_nodes(context, 'plain') as (node,):
        node.create_subscription(JointState, '/x', lambda m: None, RELIABLE)
        publisher = node.create_publisher(JointState, '/x', RELIABLE)
        publish = publisher.publish
        monkeypatch.setenv(cdr_endpoints.CDR_VARIABLE, 'rclpy')
        assert cdr_endpoints.install(node) == []
        assert [s.raw for s in node.subscriptions] == [False] and publisher.publish == publish
        monkeypatch.setenv(cdr_endpoints.CDR_VARIABLE, 'fast')
        with pytest.raises(ValueError, match="'python' or 'rclpy'"):
            cdr_endpoints.install(node)


def test_the_bus_gives_an_installed_subscription_the_message_itself(context, monkeypatch):
    monkeypatch.delenv(cdr_endpoints.CDR_VARIABLE, raising=False)
    with graph_nodes(context, 'talker', 'listener') as (talker, listener):
        got, recorded = [], []
        listener.create_subscription(JointState, '/x', got.append, RELIABLE)
        listener.create_subscription(JointState, '/x', recorded.append, RELIABLE, raw=True)
        publisher = talker.create_publisher(JointState, '/x', RELIABLE)
        for node in (talker, listener):
            cdr_endpoints.install(node)
        bus = IntraProcessBus()
        assert bus.take_over([talker, listener]) == ['/x']
        sent = joint_states(5)
        for msg in sent:
            publisher.publish(msg)
        assert bus.drain(1.0) == 10
        assert all(a is b for a, b in zip(got, sent, strict=True))
        assert [deserialize_message(data, JointState) for data in recorded] == sent
