"""scripts/run_cell.py runs the whole cell (separate processes) and reports on the run."""

import json
from pathlib import Path
import subprocess
import sys

from dualarm_sim.bringup.bag import bag_file

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'scripts' / 'run_cell.py'


def test_a_short_default_run_reports_what_happened(tmp_path):
    result = subprocess.run([sys.executable, str(SCRIPT), '--duration', '0.3', '--report',
                             str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    report = json.loads((tmp_path / 'report.json').read_text())
    assert report['ok'] and report['failure'] is None
    assert report['steps'] == 300
    assert abs(report['sim_time_s'] - 0.3) < 1e-9
    assert report['strategy'] == 'force_compensation'
    assert Path(report['scenario']).name == 'paper_section4.yaml'
    assert report['delta_m'] == 1.016e-4
    assert set(report['exit_codes']) == {'plant_simulator', 'leader_position_controller',
                                         'follower_force_controller',
                                         'compensation_supervisor', 'load_estimator',
                                         'bag_recorder'}
    assert all(code == 0 for code in report['exit_codes'].values())
    assert all(count == 300 for count in report['steps_received'].values())
    assert 0 < report['leader_torque_over_limit_max'] < 1.0     # early in the path
    assert (tmp_path / 'run.png').read_bytes()[:4] == b'\x89PNG'
    assert 'verdict                      within_bounds' in result.stdout
    # piped, not a terminal: the domain to listen in on, progress as lines with the rate
    assert 'run_cell: ROS_DOMAIN_ID=1' in result.stderr       # a private one, 100-199
    assert 'run_cell: 0.300 / 0.3 s simulated in ' in result.stderr
    assert 'in all (start, run, stop); stepping ' in result.stdout
    assert report['verdict']['verdict'] == 'within_bounds' and not report['verdict']['reasons']
    # the estimator's last word and the simulator's truth, side by side
    assert report['load_truth']['mass_kg'] == 8.0
    assert report['load_estimate']['frame_id'] == report['load_truth']['frame_id']
    assert report['load_estimate']['samples'] >= 190    # the 0.2 s publish, or a later one
    check_the_bag(bag_file(tmp_path / 'run'), report, steps=300)


def check_the_bag(path, report, steps):
    """Every message decodes (an independent reader: mcap_ros2), nothing of the run lost."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    assert (path.parent / 'metadata.yaml').read_text().startswith(
        'rosbag2_bagfile_information:')
    stamps, count = {}, 0
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        for schema, channel, _message, decoded in reader.iter_decoded_messages():
            count += 1
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            assert 'offered_qos_profiles' in channel.metadata
            header = getattr(decoded, 'header', None)
            if header is not None:
                stamps.setdefault(channel.topic, set()).add(
                    header.stamp.sec * 10 ** 9 + header.stamp.nanosec)
    assert count == sum(report['messages_recorded'].values())
    run = {k * 1_000_000 for k in range(steps)}
    for topic in ('/leader/joint_states', '/follower/joint_states', '/leader/wrench',
                  '/follower/wrench', '/leader/effort_command', '/follower/effort_command',
                  '/leader/tracking', '/compensation/status'):
        assert run <= stamps[topic], f'{topic}: {len(run - stamps[topic])} steps missing'


def test_an_unknown_scenario_is_refused(tmp_path):
    result = subprocess.run([sys.executable, str(SCRIPT), '--scenario', 'moonwalk',
                             '--report', str(tmp_path)], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 1
    assert "unknown scenario 'moonwalk'" in result.stderr
    assert 'paper_section4' in result.stderr


def estimates_in_bag(path):
    """Return the bag's /load_estimate messages: stamp -> (samples, parameters)."""
    from rclpy.serialization import deserialize_message

    from dualarm_msgs.msg import LoadEstimate
    from dualarm_sim.bringup.bag import read_messages

    estimates = {}
    for topic, _type, data, _log, _publish in read_messages(path):
        if topic == '/load_estimate':
            msg = deserialize_message(data, LoadEstimate)
            stamp = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
            estimates[(stamp, msg.sample_count)] = list(msg.parameters)
    return estimates


def test_composed_gives_the_same_run_in_one_process(tmp_path):
    """--composed: every node on one executor; lockstep makes it the same run, to the bit."""
    reports = {}
    for mode in ('processes', 'composed'):
        folder = tmp_path / mode
        args = [sys.executable, str(SCRIPT), '--duration', '0.3', '--report', str(folder)]
        result = subprocess.run(args + (['--composed'] if mode == 'composed' else []),
                                capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stdout + result.stderr
        reports[mode] = json.loads((folder / 'report.json').read_text())
    composed, processes = reports['composed'], reports['processes']
    assert composed['ok'] and composed['steps'] == 300
    assert all(count == 300 for count in composed['steps_received'].values())
    for key in ('leader_position_error_max_m', 'leader_torque_over_limit_max'):
        assert composed[key] == processes[key]
    # every figure of the run the same, though the processes' monitor had only the tracking
    # after the start and the rest from the bag (the composed one heard every topic)
    varying = {'wall_time_s', 'real_time_factor', 'bag', 'messages_received',
               'messages_recorded', 'node_rss_mb', 'node_pss_mb', 'node_cpu_s',
               'plant_status', 'exit_codes', 'load_estimate', 'load_estimate_error', 'cpu',
               'rate_plan'}
    assert {k: v for k, v in composed.items() if k not in varying} == {
        k: v for k, v in processes.items() if k not in varying}
    # the estimator took the same samples in both: the same estimates, to the bit (from the
    # bags: the report holds the last one heard, which may be the shutdown's or not)
    both = [estimates_in_bag(tmp_path / mode / 'run') for mode in ('processes',
                                                                        'composed')]
    common = set(both[0]) & set(both[1])
    assert len(common) >= 2
    assert all(both[0][stamp] == both[1][stamp] for stamp in common)
    check_the_bag(bag_file(tmp_path / 'composed' / 'run'), composed, steps=300)
