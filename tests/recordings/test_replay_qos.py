"""A replayed latched topic keeps what the run's publisher kept: a late subscriber gets the last.

/load_estimate is published live transient local with depth 1, so a node that starts late
gets the newest estimate only. Replayed (scripts/replay_bag.py) with the depth its bag
records, and with the cell's latched depth where a bag does not say one (rosbag2's), it
must do the same: 11 estimates sent, a late transient-local subscriber asking for up to 100
gets one, the eleventh.
"""

from pathlib import Path
import subprocess
import sys

import pytest
from rclpy.serialization import serialize_message
from ros_graph import Listener, graph_environment, private_domain, stop

from dualarm_sim.bringup.bag import (
    HISTORY_UNKNOWN,
    KEEP_LAST,
    RELIABLE,
    TRANSIENT_LOCAL,
    VOLATILE,
    BagWriter,
    offered_profile,
    qos_yaml,
    read_topics,
)

ROOT = Path(__file__).resolve().parents[2]
ESTIMATES = 11
SENT, HOLD = '/replay_test/sent', '/replay_test/hold'


def _write_bag(path: Path, history: int, depth: int) -> Path:
    """Write 11 /load_estimate (sample_count 0, 10, ...), then SENT, then HOLD 60 s later."""
    from std_msgs.msg import String

    from dualarm_msgs.msg import LoadEstimate

    writer = BagWriter(path)
    writer.add_topic('/load_estimate', 'dualarm_msgs/msg/LoadEstimate',
                     qos_yaml(RELIABLE, TRANSIENT_LOCAL, depth=depth, history=history))
    writer.add_topic(SENT, 'std_msgs/msg/String',
                     qos_yaml(RELIABLE, TRANSIENT_LOCAL, 1, KEEP_LAST))
    writer.add_topic(HOLD, 'std_msgs/msg/String', qos_yaml(RELIABLE, VOLATILE, 10, KEEP_LAST))
    start = 1_000_000_000_000
    for k in range(ESTIMATES):
        estimate = LoadEstimate(sample_count=10 * k, mass=float(k))
        estimate.header.stamp.nanosec = k * 1_000_000
        writer.write('/load_estimate', serialize_message(estimate), start + k * 1_000_000,
                     k * 1_000_000)
    writer.write(SENT, serialize_message(String(data='sent')), start + 20_000_000)
    # keeps the player alive (and its latched history) until the test has looked
    writer.write(HOLD, serialize_message(String(data='hold')), start + 60_000_000_000)
    writer.close()
    return path


@pytest.mark.parametrize(('history', 'depth'), [(KEEP_LAST, 1), (HISTORY_UNKNOWN, 0)],
                         ids=['depth_recorded', 'depth_not_said'])
def test_a_late_subscriber_gets_the_last_latched_message_only(tmp_path, history, depth):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from dualarm_msgs.msg import LoadEstimate

    bag = _write_bag(tmp_path / 'run', history, depth)
    recorded = offered_profile(read_topics(bag)['/load_estimate'][1])
    assert (recorded.durability, recorded.history, recorded.depth) == (
        TRANSIENT_LOCAL, history, depth)
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        listener = Listener(env, {SENT: String}, latched=(SENT,))
        late: list = []
        player = subprocess.Popen(
            [sys.executable, str(ROOT / 'scripts' / 'replay_bag.py'), str(bag), '--timing',
             'log', '--wait-for-subscribers', '0'], env=env, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True)
        try:
            # every estimate has been published once the player's next topic is heard
            listener.wait(lambda: listener.messages[SENT] or player.poll() is not None,
                          60.0, f'{SENT} from the player')
            assert player.poll() is None, player.communicate()[0]
            listener.node.create_subscription(
                LoadEstimate, '/load_estimate', late.append,
                QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL))
            listener.wait(lambda: late, 30.0, "the late subscriber's /load_estimate")
            # a writer's history comes oldest first: the first one heard is the newest kept
            assert late[0].sample_count == 10 * (ESTIMATES - 1), (
                f'the late subscriber got sample counts {[m.sample_count for m in late]}')
        finally:
            code, output = stop(player)
            for _ in range(5):                   # whatever was still on its way
                listener.executor.spin_once(timeout_sec=0.05)
            listener.close()
    assert code == 0, output
    assert f'replayed {ESTIMATES + 1} messages on 3 topics' in output
    assert [m.sample_count for m in late] == [10 * (ESTIMATES - 1)]
