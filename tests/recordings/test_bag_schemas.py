"""The bag's ros2msg schemas: every dependency is in them, bounded arrays' too.

A schema missing a dependency is what mcap_ros2 and Foxglove cannot decode; each schema
here decodes a message serialized by rclpy, field by field.
"""

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from dualarm_sim.bringup.bag import SEPARATOR, msg_definition


def decoded(type_name: str, message):
    schema = Schema(id=1, name=type_name, encoding='ros2msg',
                    data=msg_definition(type_name).encode())
    return DecoderFactory().decoder_for('cdr', schema)(serialize_message(message))


def test_a_bounded_array_field_brings_its_type_into_the_schema():
    text = msg_definition('rcl_interfaces/msg/ParameterDescriptor')
    names = [part.splitlines()[1] for part in text.split(SEPARATOR)[1:]]
    assert sorted(names) == ['MSG: rcl_interfaces/FloatingPointRange',
                             'MSG: rcl_interfaces/IntegerRange']
    message = ParameterDescriptor(name='omega', floating_point_range=[FloatingPointRange(
        from_value=1.0, to_value=50.0, step=0.5)], integer_range=[])
    value = decoded('rcl_interfaces/msg/ParameterDescriptor', message)
    assert value.name == 'omega'
    assert (value.floating_point_range[0].from_value, value.floating_point_range[0].step) \
        == (1.0, 0.5)
    assert not value.integer_range


def test_a_joint_state_decodes_from_its_schema():
    message = JointState(name=['leader_joint_1'], position=[0.25], velocity=[-1.5])
    message.header.stamp.sec, message.header.frame_id = 7, 'world'
    value = decoded('sensor_msgs/msg/JointState', message)
    assert (value.header.stamp.sec, value.header.frame_id) == (7, 'world')
    assert (list(value.name), list(value.position), list(value.velocity)) == (
        ['leader_joint_1'], [0.25], [-1.5])
