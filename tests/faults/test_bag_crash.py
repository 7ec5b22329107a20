"""bag_recorder killed with SIGKILL mid-run: the cut bag is readable and nothing older is lost.

Real graphs, each executable started as `ros2 run` starts it: the plant_simulator in realtime
mode at its default rate (1 ms steps, seven stamped topics a step, the chunks fill fast),
and a heartbeat at 20 Hz from the test process (no chunk ever fills: a timer must close
them). The test process notes when each message was sent or came. The recorder is killed (no
chance to finish its file); the file is then read with ``bringup.bag.read_messages``
and, independently, with mcap's non-seeking reader and mcap_ros2's decoder. What it must
hold: the last message written within 1 s of the kill, and every message published up to
1 s before the kill.
"""

from __future__ import annotations

import json
import signal
import time

from builtin_interfaces.msg import Time
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_graph import Listener, graph_environment, private_domain, share, start_node, stop
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String

from dualarm_sim.bringup.bag import read_messages

SECOND = 1_000_000_000
DT_NS = 1_000_000                       # the plant's default step
PLANT_TOPICS = ('/leader/joint_states', '/follower/joint_states', '/leader/wrench',
                '/follower/wrench', '/clock', '/sim/load_pose', '/sim/load_twist')
LISTENED = {'/leader/joint_states': JointState, '/clock': Clock,
            '/recorder/status': String}
RUN_S = 3.0                             # sim time the plant runs before the kill
HEARTBEAT = '/test/heartbeat'
HEARTBEAT_HZ = 20.0


def _stamp(msg) -> int:
    """Return the header stamp (the clock of a Clock) [ns] of rclpy's or mcap_ros2's msg."""
    header = getattr(msg, 'header', None)
    stamp = msg.clock if header is None else header.stamp
    return stamp.sec * SECOND + stamp.nanosec


class TimedListener(Listener):
    """A Listener that also notes the wall time [ns] at which each message came."""

    def __init__(self, env, topics, **kwargs):
        self.received: dict[str, list[tuple[int, object]]] = {t: [] for t in topics}
        super().__init__(env, topics, **kwargs)

    def _keep(self, topic, msg) -> None:
        self.received[topic].append((time.time_ns(), msg))
        self.messages[topic].append(msg)


def _status(msg) -> dict:
    return json.loads(msg.data)


def _read_independently(path) -> list[tuple[str, int, int, object]]:
    """Return (topic, log time, publish time, decoded message) of a cut file, via mcap_ros2."""
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, 'rb') as stream:
        assert NonSeekingReader(stream).get_header().profile == 'ros2'
    messages = []
    with open(path, 'rb') as stream:
        reader = NonSeekingReader(stream, decoder_factories=[DecoderFactory()])
        try:
            for _schema, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=False):
                messages.append((channel.topic, message.log_time, message.publish_time,
                                 decoded))
        except (McapError, EOFError):
            pass                        # the chunk being written at the kill
    return messages


def _kill(recorder) -> int:
    """SIGKILL the recorder; return the wall time [ns] just before."""
    kill_ns = time.time_ns()
    recorder.send_signal(signal.SIGKILL)
    recorder.wait(timeout=10.0)
    return kill_ns


def _read_cut_bag(path) -> list[tuple[str, str, bytes, int, int]]:
    """Read a cut bag with bag.read_messages; check that mcap_ros2 reads the same."""
    ours = list(read_messages(path))
    theirs = _read_independently(path)
    assert [(t, log, pub) for t, _, _, log, pub in ours] == [m[:3] for m in theirs]
    for topic, _log_time, publish_time, decoded in theirs:
        if hasattr(decoded, 'header') or hasattr(decoded, 'clock'):
            assert publish_time == _stamp(decoded), topic    # the header stamp, decoded
    assert ours, 'nothing readable in the cut bag'
    return ours


def _recording(listener, topics) -> bool:
    """Return whether the recorder said it wrote a message of each of ``topics``."""
    statuses = listener.messages['/recorder/status']
    counts = _status(statuses[-1])['messages'] if statuses else {}
    return all(counts.get(topic, 0) > 0 for topic in topics)


def test_a_recorder_killed_mid_run_loses_at_most_the_last_second(tmp_path):
    bag = tmp_path / 'killed.mcap'
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        listener = TimedListener(env, LISTENED, depth=5000, latched=('/recorder/status',))
        plant = start_node('dualarm_sim', 'plant_simulator', env,
                           [share('dualarm_sim', 'config', 'plant_simulator.yaml')],
                           ['clock_mode:=realtime', 'autostart:=false'])
        recorder = start_node('dualarm_sim', 'bag_recorder', env, (), [f'path:={bag}'])
        try:
            # before /sim/start the plant sends state 0 every 0.25 s: once the recorder has
            # written it on every plant topic, it hears every step from the first one on
            listener.wait(lambda: _recording(listener, PLANT_TOPICS)
                          or recorder.poll() is not None
                          or plant.poll() is not None, 60.0,
                          'the recorder to write state 0 of every plant topic')
            assert recorder.poll() is None and plant.poll() is None
            listener.wait_for_first_messages()
            listener.start_plant()
            listener.wait(lambda: any(_stamp(m) >= RUN_S * SECOND
                                      for m in listener.messages['/clock'][-5:])
                          or plant.poll() is not None, 60.0, f'{RUN_S} s of realtime steps')
            assert plant.poll() is None
            kill_ns = _kill(recorder)
            # the graph goes on without its recorder
            listener.wait(lambda: listener.received['/clock'][-1][0] > kill_ns + SECOND // 5,
                          10.0, 'the plant to go on after the kill')
        finally:
            listener.close()
            code, output = stop(plant)
            if recorder.poll() is None:
                stop(recorder)
        assert code == 0, output
    assert recorder.returncode == -signal.SIGKILL
    assert not (tmp_path / 'metadata.yaml').exists()       # it never finished the file

    ours = _read_cut_bag(bag)

    # the last message written is at most 1 s older than the kill
    last_log_ns = max(log for _, _, _, log, _ in ours)
    gap_s = (kill_ns - last_log_ns) / SECOND
    assert 0 <= gap_s < 1.0, gap_s

    # nothing lost: every plant step from 0 to the last written, on every plant topic ...
    stamps = {topic: [pub for t, _, _, _, pub in ours if t == topic] for topic in PLANT_TOPICS}
    last_step = len(set(stamps['/clock'])) - 1
    for topic in PLANT_TOPICS:
        steps = len(set(stamps[topic]))
        assert sorted(set(stamps[topic])) == [k * DT_NS for k in range(steps)], topic
        # every topic recorded to the end (its readers take their turns: a few steps apart)
        assert abs(steps - 1 - last_step) <= 500, (topic, steps - 1, last_step)
    # ... which includes every step the listener heard up to 1 s before the kill ...
    before = kill_ns - SECOND
    for topic in ('/leader/joint_states', '/clock'):
        heard = {_stamp(m) for wall, m in listener.received[topic] if wall <= before}
        assert heard and heard <= set(stamps[topic]), topic
    # ... and every message the recorder said it had written 1 s before the kill
    said = [_status(m)['messages'] for wall, m in listener.received['/recorder/status']
            if wall <= before]
    assert said, 'no /recorder/status 1 s before the kill'
    counts = {topic: sum(1 for t, *_ in ours if t == topic) for topic in said[-1]}
    for topic, count in said[-1].items():
        assert counts[topic] >= count, (topic, counts[topic], count)
    print(f'kill to last message {gap_s:.3f} s; {len(ours)} messages, {last_step} steps; '
          f'listener heard {len(listener.received["/clock"])} /clock; status 1 s before '
          f'the kill: {said[-1].get("/clock")} /clock, bag {counts.get("/clock")}')


def test_a_recorder_killed_at_low_traffic_has_closed_its_chunks_on_time(tmp_path):
    bag = tmp_path / 'killed.mcap'
    sent: list[int] = []               # the heartbeats' stamps = their wall send times [ns]
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        listener = TimedListener(env, {'/recorder/status': String},
                                 latched=('/recorder/status',))
        publisher = listener.node.create_publisher(
            Header, HEARTBEAT, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))

        def beat() -> None:
            now = time.time_ns()
            publisher.publish(Header(stamp=Time(sec=now // SECOND, nanosec=now % SECOND),
                                     frame_id='heartbeat'))
            sent.append(now)

        listener.node.create_timer(1.0 / HEARTBEAT_HZ, beat)
        recorder = start_node('dualarm_sim', 'bag_recorder', env, (), [f'path:={bag}'])
        try:
            listener.wait(lambda: _recording(listener, [HEARTBEAT])
                          or recorder.poll() is not None, 60.0,
                          f'the recorder to write {HEARTBEAT}')
            assert recorder.poll() is None
            beats = len(sent)
            listener.wait(lambda: len(sent) >= beats + int(2.5 * HEARTBEAT_HZ), 30.0,
                          '2.5 s of heartbeats')
            kill_ns = _kill(recorder)
        finally:
            listener.close()
            if recorder.poll() is None:
                stop(recorder)
    assert recorder.returncode == -signal.SIGKILL
    assert bag.stat().st_size < 64 * 1024       # no chunk filled: the timer closed them

    ours = _read_cut_bag(bag)
    last_log_ns = max(log for _, _, _, log, _ in ours)
    gap_s = (kill_ns - last_log_ns) / SECOND
    assert 0 <= gap_s < 1.0, gap_s
    recorded = [pub for topic, _, _, _, pub in ours if topic == HEARTBEAT]
    assert len(recorded) == len(set(recorded)) and set(recorded) <= set(sent)
    expected = [s for s in sent if recorded[0] <= s <= kill_ns - SECOND]
    assert len(expected) >= 1.5 * HEARTBEAT_HZ - 1
    assert set(expected) <= set(recorded), sorted(set(expected) - set(recorded))
    print(f'kill to last message {gap_s:.3f} s; {len(recorded)} heartbeats in the bag, '
          f'{len(expected)} sent from the first recorded to 1 s before the kill')


def test_a_bag_writer_closes_its_chunk_on_time_and_the_open_file_reads(tmp_path, monkeypatch):
    """The writer alone, its clock in the test's hand: no graph, no waiting."""
    from types import SimpleNamespace

    from rclpy.serialization import serialize_message

    import dualarm_sim.bringup.bag as bag_module
    from dualarm_sim.bringup.bag import BagWriter

    now = [100.0]
    monkeypatch.setattr(bag_module, 'time', SimpleNamespace(monotonic=lambda: now[0]))
    path = tmp_path / 'open.mcap'
    writer = BagWriter(path, flush_period=0.5)
    writer.add_topic('/test/heartbeat', 'std_msgs/msg/Header')
    data = serialize_message(Header())
    writer.write('/test/heartbeat', data, 1)
    now[0] += 0.49
    writer.write('/test/heartbeat', data, 2)
    assert not writer.flush_if_due()
    assert list(read_messages(path)) == []              # both still in the open chunk
    now[0] += 0.02                                      # the first is 0.51 s old
    writer.write('/test/heartbeat', data, 3)            # a write closes the chunk
    assert [log for *_, log, _ in read_messages(path)] == [1, 2, 3]
    writer.write('/test/heartbeat', data, 4)
    now[0] += 0.5
    assert writer.flush_if_due()                        # a timer closes it: no message came
    assert [log for *_, log, _ in read_messages(path)] == [1, 2, 3, 4]
    assert not writer.flush_if_due()                    # nothing left to write
    writer.close()
    assert [log for *_, log, _ in read_messages(path)] == [1, 2, 3, 4]
    assert (tmp_path / 'metadata.yaml').is_file()
