"""Our bags read with Foxglove's own readers: every message decodes, as mcap_ros2 decodes it.

A lockstep run of the cell records a bag; node runs tests/foxglove_reader/read_bag.mjs over it
(@mcap/core's indexed and stream readers, @foxglove/rosmsg's schema parser and
@foxglove/rosmsg2-serialization's MessageReader, as Foxglove reads a ROS 2 MCAP file), and
over a copy cut short as a killed recorder leaves one (no summary, a chunk half written).
Against the Python readers (mcap_ros2's decoder; dualarm_sim.bringup.bag's, metadata.yaml's
counts): the same topics and counts, no decode error, every decoded message equal field by
field (floats to the bit), the latched topics transient local.

The npm packages come from scripts/setup.sh (``npm ci`` in tests/foxglove_reader); without
node and npm the test skips.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import shutil
import struct
import subprocess

import pytest
from ros_graph import recorded_run
import yaml

from dualarm_sim.bringup.bag import (
    TRANSIENT_LOCAL,
    VOLATILE,
    bag_file,
    offered_qos,
    read_messages,
    read_topics,
)

ROOT = Path(__file__).resolve().parents[2]
READER = ROOT / 'tests' / 'foxglove_reader'
LATCHED = ('/sim/load_parameters', '/load_estimate', '/sim/status')
DURABILITY = {TRANSIENT_LOCAL: 'transient_local', VOLATILE: 'volatile'}
WAYS = ('indexed', 'stream')
JOINTS = [f'leader_joint_{i}' for i in range(1, 7)]

pytestmark = pytest.mark.skipif(
    shutil.which('node') is None or shutil.which('npm') is None,
    reason="no node and npm on PATH: Foxglove's readers (npm packages) cannot run here")


def foxglove_read(path: Path, *options: str) -> dict:
    """Return what read_bag.mjs says of a bag (its JSON, int64s as ints)."""
    result = subprocess.run(['node', str(READER / 'read_bag.mjs'), str(path), *options],
                            capture_output=True, text=True, timeout=120, cwd=READER)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout, object_hook=_int64)


def _int64(obj: dict) -> object:
    return int(obj['$bigint']) if set(obj) == {'$bigint'} else obj


def plain(value: object) -> object:
    """Return an mcap_ros2 value as read_bag.mjs writes a decoded one (JSON's types)."""
    if hasattr(value, '__slots__'):
        return {name: plain(getattr(value, name)) for name in value.__slots__}
    if isinstance(value, bytes | bytearray):
        return list(value)
    if isinstance(value, list | tuple):
        return [plain(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return {'$float': {'nan': 'NaN', 'inf': 'Infinity', '-inf': '-Infinity'}[str(value)]}
    return value


def mcap_ros2_read(path: Path, cut: bool = False) -> dict[str, dict[int, dict]]:
    """Return each topic's messages by sequence number, as mcap_ros2 decodes them.

    In file order (the non-seeking reader): with ``cut``, as far as the file is whole.
    """
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader
    from mcap_ros2.decoder import DecoderFactory

    topics: dict[str, dict[int, dict]] = {}
    with open(path, 'rb') as stream:
        reader = NonSeekingReader(stream, decoder_factories=[DecoderFactory()])
        try:
            for _, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=False):
                topics.setdefault(channel.topic, {})[message.sequence] = {
                    'log_time': message.log_time, 'publish_time': message.publish_time,
                    'message': plain(decoded)}
        except (McapError, EOFError, struct.error):     # as dualarm_sim.bringup.bag reads one
            if not cut:
                raise
    return topics


def counts_of(path: Path) -> dict[str, int]:
    """Return each topic's message count, by dualarm_sim.bringup.bag's reader (file order)."""
    counts: dict[str, int] = {}
    for topic, *_ in read_messages(path):
        counts[topic] = counts.get(topic, 0) + 1
    return counts


def rclpy_read(path: Path, topic: str, sequences) -> dict[int, dict]:
    """Return messages of a JointState or WrenchStamped topic as rclpy deserializes them."""
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    kinds = {'sensor_msgs/msg/JointState': JointState,
             'geometry_msgs/msg/WrenchStamped': WrenchStamped}
    found, counts = {}, {}
    for name, type_name, data, _, _ in read_messages(path):
        sequence = counts[name] = counts.get(name, -1) + 1
        if name == topic and sequence in sequences:
            found[sequence] = ros_plain(deserialize_message(data, kinds[type_name]))
    return found


def ros_plain(value: object) -> object:
    """Return an rclpy message as read_bag.mjs writes a decoded one (JSON's types)."""
    if hasattr(value, 'get_fields_and_field_types'):
        return {name: ros_plain(getattr(value, name))
                for name in value.get_fields_and_field_types()}
    if hasattr(value, 'tolist'):                    # array.array, numpy arrays
        return value.tolist()
    if isinstance(value, list | tuple):
        return [ros_plain(item) for item in value]
    return value


def check_decoded(found: dict, expected: dict[str, dict[int, dict]], way: str) -> None:
    """Every message of every topic decoded, with mcap_ros2's values to the bit."""
    for topic, seen in found['topics'].items():
        assert seen['decode_errors'] == 0, f'{way} {topic}: {seen["first_error"]}'
        # rmw_fastrtps pads a message to a multiple of 4 bytes; more left is a wrong schema
        assert seen['trailing_bytes_max'] <= 3, f'{way} {topic}: {seen["trailing_bytes_max"]}'
        assert seen['schema_encoding'] == 'ros2msg' and seen['message_encoding'] == 'cdr'
        messages = {int(sequence): entry for sequence, entry in seen['messages'].items()}
        assert len(messages) == seen['count'], f'{way} {topic}'
        assert messages == expected.get(topic, {}), f'{way} {topic}: decoded otherwise'


@pytest.fixture(scope='module')
def bag(tmp_path_factory) -> Path:
    """A 0.2 s lockstep run's bag folder."""
    if not (READER / 'node_modules' / '@mcap' / 'core').is_dir():
        pytest.fail('node and npm are here but tests/foxglove_reader/node_modules is not: '
                    'run scripts/setup.sh (it runs npm ci there)')
    return recorded_run(tmp_path_factory.mktemp('foxglove'))


def test_foxglove_reads_every_message_of_a_recorded_bag_as_mcap_ros2_does(bag):
    found = foxglove_read(bag, '--all')
    path = bag_file(bag)
    assert found['file'] == str(path)
    expected = mcap_ros2_read(path)
    counts = counts_of(path)
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    listed = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert {topic: count for topic, count in listed.items() if count} == counts
    assert sum(counts.values()) >= 2000                     # 0.2 s at 1 kHz, ~20 topics
    for way in WAYS:
        read = found['readers'][way]
        assert 'error' not in read or read['error'] is None, read.get('error')
        assert read['profile'] == 'ros2'
        assert set(read['topics']) == set(read_topics(path)) == set(listed), way
        assert {topic: seen['count'] for topic, seen in read['topics'].items()} == listed
        check_decoded(read, expected, way)
        # what the run was: the metadata record and the scenario file, which Foxglove lists
        assert read['metadata'] == ['dualarm_run'], way
        assert read['attachments'] == [{'name': 'scenario.yaml',
                                        'media_type': 'application/yaml'}], way
    assert found['readers']['stream']['complete'] and found['readers']['stream']['bytes_left'] == 0
    assert found['readers']['indexed']['statistics_message_count'] == sum(counts.values())
    # a few values by name, as a Foxglove panel shows them, and as rclpy deserializes them
    topics = found['readers']['indexed']['topics']
    assert topics['/leader/joint_states']['schema'] == 'sensor_msgs/msg/JointState'
    assert topics['/follower/wrench']['schema'] == 'geometry_msgs/msg/WrenchStamped'
    first_state = topics['/leader/joint_states']['messages']['0']['message']
    assert first_state['name'] == JOINTS and first_state['header']['stamp'] == {'sec': 0,
                                                                                'nanosec': 0}
    for topic in ('/leader/joint_states', '/follower/wrench'):
        last = topics[topic]['count'] - 1
        decoded = {sequence: topics[topic]['messages'][str(sequence)]['message']
                   for sequence in (0, last)}
        assert decoded == rclpy_read(path, topic, (0, last)), topic
    last_wrench = topics['/follower/wrench']['messages'][str(last)]['message']
    assert last_wrench['header']['frame_id'] == 'follower_ft_sensor'
    assert any(last_wrench['wrench']['force'].values())


def test_foxglove_sees_the_latched_topics_transient_local(bag):
    found = foxglove_read(bag)
    qos = {topic: offered_qos(text) for topic, (_, text) in read_topics(bag).items()}
    for way in WAYS:
        topics = found['readers'][way]['topics']
        for topic in LATCHED:
            assert topics[topic]['durability'] == 'transient_local', f'{way} {topic}'
            assert topics[topic]['count'] >= 1, f'{way} {topic}'
        for topic, seen in topics.items():
            assert seen['has_offered_qos_profiles'], f'{way} {topic}'
            assert seen['durability'] == DURABILITY[qos[topic][1]], f'{way} {topic}'
        assert topics['/leader/joint_states']['durability'] == 'volatile'


@pytest.mark.parametrize('kept', [0.3, 0.7])
def test_a_bag_cut_short_reads_with_foxglove_s_stream_reader_up_to_its_last_whole_chunk(
        bag, tmp_path, kept):
    whole = bag_file(bag).read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(whole[:int(len(whole) * kept)])     # no summary, a record cut in two
    found = foxglove_read(cut, '--all')
    # no footer: the indexed reader refuses it, and Foxglove reads it as a stream
    assert found['readers']['indexed'].get('error'), found['readers']['indexed']
    stream = found['readers']['stream']
    assert stream['error'] is None and not stream['complete'] and stream['bytes_left'] > 0
    counts = counts_of(cut)
    assert 0 < sum(counts.values()) < sum(counts_of(bag).values())
    assert {topic: seen['count'] for topic, seen in stream['topics'].items()
            if seen['count']} == counts
    check_decoded(stream, mcap_ros2_read(cut, cut=True), 'stream')
    for topic in LATCHED:
        if topic in stream['topics']:
            assert stream['topics'][topic]['durability'] == 'transient_local', topic
