"""A recorded run replayed into a listener gives back the recorded messages, unchanged."""

from pathlib import Path
import subprocess
import sys

from rclpy.serialization import deserialize_message
from ros_graph import Listener, graph_environment, private_domain

from dualarm_control.bag import read_messages
from dualarm_msgs.msg import LeaderTracking

ROOT = Path(__file__).resolve().parents[1]


def test_replay_republishes_the_recorded_messages(tmp_path):
    run = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'run_cell.py'), '--duration',
                          '0.2', '--report', str(tmp_path)], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    bag = tmp_path / 'run.mcap'
    recorded = [deserialize_message(data, LeaderTracking)
                for topic, _, data, _, _ in read_messages(bag) if topic == '/leader/tracking']
    assert len(recorded) >= 200
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        listener = Listener(env, {'/leader/tracking': LeaderTracking}, depth=1000)
        player = subprocess.Popen(
            [sys.executable, str(ROOT / 'scripts' / 'replay_bag.py'), str(bag), '--rate', '0',
             '--topics', '/leader/tracking', '--wait-for-subscribers', '20'], env=env,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            listener.wait(lambda: len(listener.messages['/leader/tracking']) >= len(recorded),
                          60.0, 'the replayed messages')
        finally:
            output, _ = player.communicate(timeout=60)
            listener.close()
    assert player.returncode == 0, output
    assert f'replayed {len(recorded)} messages on 1 topics' in output
    assert listener.messages['/leader/tracking'] == recorded
