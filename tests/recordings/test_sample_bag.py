"""The sample bag in bags/ reads with an independent reader and agrees with its metadata."""

from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import yaml

BAG = Path(__file__).resolve().parents[2] / 'bags' / 'sample'


def test_sample_bag_decodes_and_matches_its_metadata():
    metadata = yaml.safe_load((BAG / 'metadata.yaml').read_text())
    info = metadata['rosbag2_bagfile_information']
    assert info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['sample_0.mcap']
    expected = {t['topic_metadata']['name']: t['message_count']
                for t in info['topics_with_message_count']}
    counts = {}
    with open(BAG / 'sample_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert decoded is not None
    assert counts == {topic: count for topic, count in expected.items() if count}
    assert sum(counts.values()) == info['message_count']
    assert counts['/leader/tracking'] >= 500          # 0.5 s at 1 kHz
    assert (BAG / 'sample_0.mcap').stat().st_size < 5 * 2 ** 20


def test_sample_bag_says_its_qos_and_its_run():
    from dualarm_sim.bringup.bag import (
        TRANSIENT_LOCAL,
        VOLATILE,
        offered_qos,
        read_run,
        read_topics,
    )

    topics = read_topics(BAG)
    for topic in ('/load_estimate', '/sim/load_parameters', '/sim/status'):
        assert offered_qos(topics[topic][1])[1] == TRANSIENT_LOCAL, topic
    assert offered_qos(topics['/leader/joint_states'][1])[1] == VOLATILE
    run = read_run(BAG)
    assert run['strategy'] == 'force_compensation' and run['namespace'] == '/'
    assert run['parameters']['plant_simulator']['load_mass'] == 8.0
