"""The hot paths made fast give what the plain ones gave, and the run reports its costs.

Conversions take a fast path for the usual message (joint names in the expected order,
every value plausible) and the general one otherwise, and build the loop's messages by
filling their slots (the constructors with ROS_PYTHON_CHECK_FIELDS=1); the monitor reads
stamps from raw CDR. Each is checked against the plain way here. The last tests run the
cell: nothing is imported while it steps (a first import is a pause of milliseconds in a
realtime loop), and every node's peak memory and the plant's step-period percentiles are in
report.json (their values are benchmarks, not tests: scripts/bench.py).
"""

import json
import math
from pathlib import Path
import subprocess
import sys

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Wrench, WrenchStamped
from graph_verdict import exited_within_bounds_but_for_timing
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from dualarm_control.nodes import conversions
from dualarm_control.transport.cdr import cdr_stamp
from dualarm_control.transport.runner import EXECUTOR_VARIABLE, executor_kind

ROOT = Path(__file__).resolve().parents[2]
NAMES = [f'leader_joint_{j}' for j in range(1, 7)]


def joint_state(names, position):
    return JointState(name=list(names), position=[float(v) for v in position])


def test_joint_values_in_order_equals_any_order_to_the_bit():
    rng = np.random.default_rng(3)
    position = rng.normal(size=6)
    in_order = conversions.joint_values(joint_state(NAMES, position), 'position', NAMES)
    order = rng.permutation(6)
    shuffled = conversions.joint_values(
        joint_state([NAMES[i] for i in order], position[order]), 'position', NAMES)
    assert in_order.dtype == shuffled.dtype == np.float64
    assert in_order.tobytes() == shuffled.tobytes() == position.tobytes()


@pytest.mark.parametrize('bad, words', [
    (math.nan, 'not finite'), (math.inf, 'not finite'), (-math.inf, 'not finite'),
    (2e6, 'implausibly large'), (-2e6, 'implausibly large')])
def test_a_bad_value_is_refused_in_the_same_words_either_way(bad, words):
    position = [0.1, 0.2, bad, 0.4, 0.5, 0.6]
    for names, values in ((NAMES, position), (NAMES[::-1], position[::-1])):
        with pytest.raises(conversions.MessageError, match=words):
            conversions.joint_values(joint_state(names, values), 'position', NAMES)
    with pytest.raises(conversions.MessageError, match=words):
        conversions.checked(np.array([[0.0, bad], [1.0, 2.0]]), 'a matrix')


def test_plausible_values_pass_unchanged_at_the_bound():
    array = np.array([1e6, -1e6, 0.0, 5e-324])
    assert conversions.checked(array, 'x') is array
    assert conversions.checked(np.zeros(0), 'empty').size == 0


def test_built_messages_equal_hand_built_ones_and_survive_cdr():
    rng = np.random.default_rng(8)
    for k in range(50):
        ns = int(rng.integers(0, 2 ** 31 * 10 ** 9))       # Time.sec is an int32
        stamp = conversions.nanoseconds_to_stamp(ns)
        assert stamp == Time(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)
        q, qd, effort = rng.normal(size=(3, 6)) * 10.0 ** rng.integers(-300, 300, size=(3, 6))
        fields = [q, qd, None if k % 3 else effort]
        built = conversions.make_joint_state(NAMES, stamp, *fields, frame_id=f'f{k}')
        plain = JointState(name=list(NAMES), position=q.tolist(), velocity=qd.tolist(),
                           effort=[] if fields[2] is None else effort.tolist())
        plain.header.stamp, plain.header.frame_id = stamp, f'f{k}'
        wrench = rng.normal(size=6) * 100.0
        built_wrench = conversions.make_wrench_stamped(wrench, stamp, 'world')
        plain_wrench = WrenchStamped()
        plain_wrench.header.stamp, plain_wrench.header.frame_id = stamp, 'world'
        w = plain_wrench.wrench
        w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z = wrench.tolist()
        for msg, expected in ((built, plain), (built_wrench, plain_wrench),
                              (conversions.array_to_wrench(wrench), w)):
            assert msg == expected
            assert deserialize_message(serialize_message(msg), type(msg)) == expected
        assert isinstance(conversions.array_to_wrench(wrench, Wrench()), Wrench)


def test_the_header_stamp_is_read_from_raw_cdr():
    """What the starter's monitor and the recorder read of every stamped message."""
    for sec, nanosec in ((0, 0), (3, 999_999_999), (2 ** 31 - 1, 1)):
        msg = WrenchStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = 'world'
        assert cdr_stamp(serialize_message(msg)) == sec * 1_000_000_000 + nanosec


def test_the_executor_is_chosen_by_the_environment(monkeypatch):
    monkeypatch.delenv(EXECUTOR_VARIABLE, raising=False)
    assert executor_kind() == 'events'
    monkeypatch.setenv(EXECUTOR_VARIABLE, 'single')
    assert executor_kind() == 'single'
    monkeypatch.setenv(EXECUTOR_VARIABLE, 'threads')
    with pytest.raises(ValueError, match=EXECUTOR_VARIABLE):
        executor_kind()


def test_a_run_reports_each_nodes_memory_and_the_step_period_percentiles(tmp_path):
    result = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'run_cell.py'),
                             '--realtime', '--duration', '0.3', '--no-record', '--keep-rate',
                             '--report', str(tmp_path)],
                            capture_output=True, text=True, timeout=300)
    report = json.loads((tmp_path / 'report.json').read_text())
    assert exited_within_bounds_but_for_timing(result.returncode, report), (
        result.stdout + result.stderr)
    nodes = {'plant_simulator', 'leader_position_controller', 'follower_force_controller',
             'compensation_supervisor', 'load_estimator'}
    assert set(report['node_rss_mb']) == set(report['node_pss_mb']) == nodes
    assert set(report['node_cpu_s']) == nodes
    assert all(20 < mb < 2000 for mb in report['node_rss_mb'].values())
    # shared libraries are counted in full in each RSS, divided among processes in PSS
    assert all(5 < report['node_pss_mb'][n] < report['node_rss_mb'][n] for n in nodes)
    assert all(cpu > 0 for cpu in report['node_cpu_s'].values())
    period = report['plant_status']['step_period_s']
    assert period['count'] == report['realtime']['steps'] - 1
    assert 0 < period['min'] <= period['p50'] <= period['p99'] <= period['max']
    assert 0 <= period['deviation_p50'] <= period['deviation_p99']
    # deviation = |T - control period|: its largest value is the period furthest from it
    target = report['control_period_s']
    assert period['deviation_p99'] <= max(period['max'] - target, target - period['min'])


# Runs the composed cell (every node in this process, recording) and prints the modules
# that were imported between /sim/start and the plant's last step, and the tracking
# messages the bag got.
IMPORTS_DURING_RUN = """
import sys
from pathlib import Path
from dualarm_sim.bringup.starter.cell_run import run
from dualarm_sim.bringup.starter.monitor import Monitor
from dualarm_sim.bringup.starter.run_options import RunOptions
seen = {}
start_plant, plant_status = Monitor.start_plant, Monitor.plant_status
def started(self, *args):
    result = start_plant(self, *args)
    seen['start'] = set(sys.modules)
    return result
def status(self):
    result = plant_status(self)
    if result.get('finished') and 'end' not in seen:
        seen['end'] = set(sys.modules)
    return result
Monitor.start_plant, Monitor.plant_status = started, status
report = run(RunOptions(strategy=sys.argv[1], duration=1.2, composed=True, progress=False,
                        report=Path(sys.argv[2]), bag=Path(sys.argv[2]) / 'run.mcap'))
assert report['ok'], report['failure']
print('imported mid-run:', sorted(seen['end'] - seen['start']))
print('recorded:', report['messages_recorded']['/leader/tracking'])
"""


@pytest.mark.parametrize('strategy', ['force_compensation', 'load_estimation'])
def test_nothing_is_imported_while_the_cell_steps_and_its_bag_keeps_all(strategy, tmp_path):
    result = subprocess.run([sys.executable, '-c', IMPORTS_DURING_RUN, strategy,
                             str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'imported mid-run: []' in result.stdout.splitlines(), result.stdout
    # and the in-process recorder kept every step past its queue depth of 1000 (it took
    # the loop's topics over DDS, one message a spin, and lost 190 of 1200 steps)
    recorded = int(result.stdout.split('recorded:')[1].split()[0])
    assert recorded >= 1200, result.stdout
