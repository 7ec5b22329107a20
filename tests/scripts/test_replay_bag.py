"""A recorded run replayed into a listener gives back the recorded messages, unchanged."""

from pathlib import Path
import subprocess
import sys
import time

from rclpy.serialization import deserialize_message
from ros_graph import Listener, graph_environment, private_domain, recorded_run

from dualarm_msgs.msg import LeaderTracking
from dualarm_sim.bringup.bag import read_messages

ROOT = Path(__file__).resolve().parents[2]


def test_replay_republishes_the_recorded_messages(tmp_path):
    bag = recorded_run(tmp_path)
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


def test_latched_topics_replay_latched_with_the_simulation_s_clock(tmp_path):
    from builtin_interfaces.msg import Time  # noqa: F401 - rosgraph's Clock needs it
    from rosgraph_msgs.msg import Clock

    from dualarm_msgs.msg import LoadEstimate
    from dualarm_sim.bringup.bag import TRANSIENT_LOCAL, offered_qos, read_topics

    bag = recorded_run(tmp_path)
    # the publishers' own QoS is in the bag, and in metadata.yaml
    topics = read_topics(bag)
    assert offered_qos(topics['/load_estimate'][1])[1] == TRANSIENT_LOCAL
    assert offered_qos(topics['/sim/load_parameters'][1])[1] == TRANSIENT_LOCAL
    assert offered_qos(topics['/leader/joint_states'][1])[1] != TRANSIENT_LOCAL
    assert '  durability: 1' in (bag / 'metadata.yaml').read_text()
    # a name the bag does not have is refused, with what it has
    wrong = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'replay_bag.py'),
                            '--topics', '/load_estimat', str(bag)], capture_output=True,
                           text=True, timeout=60)
    assert wrong.returncode == 2 and 'has no topic /load_estimat; it has: ' in wrong.stderr
    assert '/load_estimate' in wrong.stderr
    estimates = [data for topic, _, data, _, _ in read_messages(bag)
                 if topic == '/load_estimate']
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        # a transient-local reader: a volatile replay would not even match it
        listener = Listener(env, {'/load_estimate': LoadEstimate, '/clock': Clock},
                            latched=('/load_estimate',))
        # the bag after the options (argparse's intermixed parse), half the simulation's speed
        started = time.monotonic()
        player = subprocess.run(
            [sys.executable, str(ROOT / 'scripts' / 'replay_bag.py'), '--topics',
             '/load_estimate', '/leader/tracking', str(bag), '--clock', '--rate', '0.5',
             '--wait-for-subscribers', '20'], env=env, capture_output=True, text=True,
            timeout=120)
        elapsed = time.monotonic() - started
        try:
            listener.wait(lambda: len(listener.messages['/load_estimate']) >= len(estimates),
                          30.0, 'the replayed estimates')
        finally:
            listener.close()
    assert player.returncode == 0, player.stdout + player.stderr
    assert len(listener.messages['/load_estimate']) == len(estimates) >= 2
    clock = [m.clock.sec + m.clock.nanosec * 1e-9 for m in listener.messages['/clock']]
    assert clock and 0.0 <= min(clock) and max(clock) <= 0.2 + 1e-9     # sim time, not wall
    assert clock == sorted(clock)
    assert elapsed >= 2 * (max(clock) - min(clock))        # paced by the stamps at rate 0.5
