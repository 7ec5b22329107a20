"""The graph in real time controls the cell as lockstep does, and stops it when it cannot.

Five processes at their default 250 Hz and every node composed at 1 kHz, the paper's
Section 4 with Strategy 2, against the twin in lockstep at the same control period: the
leader's torque ratio within 10 %, its eps within 10 % + 0.02 mm, the same verdict (the
margin's tolerances, dualarm_sim/margin.py). How many commands came late is the
benchmark's to say (scripts/bench.py), not a test's. Then a loop made to diverge on
purpose: the protective stop ends the run, says why, and no drive got more than its limit.
"""

import json
from pathlib import Path
import subprocess
import sys

from graph_verdict import exited_within_bounds_but_for_timing
import numpy as np
import pytest
import yaml

from dualarm_control.arm_description import load_arm
from dualarm_sim.bringup.starter.install_paths import scenario_path
from dualarm_sim.closed_loop import run_scenario, scenario_values
from dualarm_sim.margin import figures, holds

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'scripts' / 'run_cell.py'


def run_cell(tmp_path, *options):
    result = subprocess.run([sys.executable, str(SCRIPT), '--realtime', '--report',
                             str(tmp_path), *options], capture_output=True, text=True,
                            timeout=600)
    report_path = tmp_path / 'report.json'
    assert report_path.is_file(), result.stdout + result.stderr
    return result, json.loads(report_path.read_text())


def graph_figures(report):
    """The figures margin.holds compares, the verdict without its realtime timing."""
    verdict = report['verdict']
    timing_only = verdict['verdict'] == 'degraded' and verdict['reasons'] == (
        verdict['timing_reasons'])
    return {'ratio': report['leader_torque_over_limit_max'],
            'eps_m': report['leader_position_error_max_m'],
            'verdict': 'within_bounds' if timing_only else verdict['verdict']}


@pytest.mark.parametrize('mode, period, options', [
    ('five processes', 0.004, []),
    ('composed', 0.001, ['--composed', '--no-record']),
])
def test_the_graph_in_real_time_keeps_the_figures_of_lockstep(tmp_path, mode, period, options):
    # the default rates as they are (--keep-rate); a slow hour may make the run degraded for
    # its timing (rate, late commands), which the verdict says and the figures then show
    result, report = run_cell(tmp_path, '--keep-rate', *options)
    assert exited_within_bounds_but_for_timing(result.returncode, report), (
        result.stdout + result.stderr)
    assert report['control_period_s'] == period and report['clock_mode'] == 'realtime'
    assert report['realtime']['finished']
    values = scenario_values(scenario_path('paper_section4'))
    lockstep = figures(run_scenario(values, control_period=period))
    assert holds(graph_figures(report), lockstep), (mode, report['verdict'], lockstep)
    # what the plant measured of the graph's timing, for the twin (scripts/fit_timing.py)
    timing = report['plant_status']['timing']
    assert timing['probe'] == (mode == 'five processes')
    assert timing['states'] >= report['realtime']['steps'] - 1
    assert 0 < timing['leader'][50] < timing['leader'][99]
    if mode == 'five processes':
        assert set(report['scheduling']) >= {'plant_simulator', 'load_estimator'}


def test_a_loop_made_to_diverge_ends_in_a_protective_stop(tmp_path):
    # the follower's force integral 100 times its default: the follower winds up against
    # the leader through the grasp until its drives sit at their limits
    scenario = yaml.safe_load(scenario_path('paper_section4').read_text())
    follower = {'/**/follower_force_controller': {'ros__parameters': {'force_ki': 200.0}}}
    path = tmp_path / 'diverging.yaml'        # its /** cell section stays last (rcl's -p)
    path.write_text(yaml.safe_dump({**follower, **scenario}, sort_keys=False))
    result, report = run_cell(tmp_path, '--keep-rate', '--scenario', str(path))
    assert result.returncode == 4, result.stdout + result.stderr
    verdict = report['verdict']
    stop = verdict['protective_stop']
    assert verdict['verdict'] == 'protective_stop' and stop is not None
    assert 'follower drives were asked for their torque limit' in stop['reason']
    assert stop['time_s'] < 2.0                      # the twin: 0.71 s in lockstep
    assert 'protective stop at' in result.stdout and stop['reason'] in result.stdout
    status = report['plant_status']
    assert status['finished'] and status['protective_stop'] == stop
    # the run ends once the drives held for safety_stop_time (0.2 s) after the stop
    assert status['step'] * report['control_period_s'] <= stop['time_s'] + 0.25
    # no drive applied more than its limit: the bag's applied efforts
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from dualarm_sim.bringup.bag import read_messages

    limits = {role: load_arm('puma560', f'{role}_').torque_limits for role in ('leader',
                                                                           'follower')}
    limits['leader'][5] = 3.0                        # the scenario's joint 6
    efforts = {role: [] for role in limits}
    for topic, _, data, _, _ in read_messages(tmp_path / 'run'):
        for role in limits:
            if topic == f'/{role}/joint_states':
                efforts[role].append(deserialize_message(data, JointState).effort)
    for role, applied in efforts.items():
        assert len(applied) > 100
        assert np.all(np.abs(np.array(applied)) <= limits[role] + 1e-9), role
    # the plant said so in its log and on /diagnostics (ERROR, the reason as its message)
    assert 'both arms hold' in (tmp_path / 'plant_simulator.log').read_text()
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    said = [status for topic, _, data, _, _ in read_messages(tmp_path / 'run')
            if topic == '/diagnostics'
            for status in deserialize_message(data, DiagnosticArray).status
            if status.name == 'plant_simulator']
    assert any(s.level == DiagnosticStatus.ERROR and s.message == 'protective stop: '
               + stop['reason'] for s in said), [s.message for s in said]
