"""The sample bag in bags/ reads with an independent reader and agrees with its metadata."""

from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import yaml

BAGS = Path(__file__).resolve().parents[1] / 'bags'


def test_sample_bag_decodes_and_matches_its_metadata():
    metadata = yaml.safe_load((BAGS / 'metadata.yaml').read_text())
    info = metadata['rosbag2_bagfile_information']
    assert info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['sample.mcap']
    expected = {t['topic_metadata']['name']: t['message_count']
                for t in info['topics_with_message_count']}
    counts = {}
    with open(BAGS / 'sample.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert decoded is not None
    assert counts == {topic: count for topic, count in expected.items() if count}
    assert sum(counts.values()) == info['message_count']
    assert counts['/leader/tracking'] >= 500          # 0.5 s at 1 kHz
    assert (BAGS / 'sample.mcap').stat().st_size < 5 * 2 ** 20
