"""scripts/run_cell.py --realtime: the plant on its wall-clock timer, nobody in lockstep.

What the run achieves on this machine is a benchmark, not a test; the test checks that a
realtime run ends cleanly and reports what the plant counted. Five processes exchange at
250 Hz by default (run_options.REALTIME_PROCESSES_PERIOD), over the scenario's 1 ms physics.
"""

import json
from pathlib import Path
import subprocess
import sys

from graph_verdict import exited_within_bounds_but_for_timing

from dualarm_control.verdict import LATE_LIMIT, RATE_TOLERANCE

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'scripts' / 'run_cell.py'
SCENARIO = ROOT / 'ros2_ws' / 'src' / 'dualarm_control' / 'scenarios' / 'paper_section4.yaml'


def test_a_short_realtime_run_reports_rate_jitter_and_late_commands(tmp_path):
    # --keep-rate: the default rate whatever the step timed before the start predicts
    result = subprocess.run([sys.executable, str(SCRIPT), '--realtime', '--duration', '1',
                             '--keep-rate', '--report', str(tmp_path)],
                            capture_output=True, text=True, timeout=300)
    report = json.loads((tmp_path / 'report.json').read_text())
    assert exited_within_bounds_but_for_timing(result.returncode, report), (
        result.stdout + result.stderr)
    assert report['ok'] and report['failure'] is None and report['interrupted'] is None
    assert report['clock_mode'] == 'realtime'
    assert all(code == 0 for code in report['exit_codes'].values()), report['exit_codes']
    status = report['plant_status']
    assert status['clock_mode'] == 'realtime' and status['finished']
    realtime = report['realtime']
    assert set(realtime) == {'finished', 'steps', 'wall_time_s', 'target_rate_hz',
                             'achieved_rate_hz', 'real_time_factor', 'step_period_s',
                             'period_jitter_s', 'late', 'missing', 'late_fraction',
                             'missing_fraction', 'missed_fraction', 'rejected'}
    steps = realtime['steps']
    assert steps == 250 and realtime['target_rate_hz'] == 250.0         # 1 s at 4 ms
    assert report['control_period_s'] == 0.004 and status['control_period'] == 0.004
    # a timer steps at most once a period on average (it skips, it does not burst)
    assert 0 < realtime['achieved_rate_hz'] <= 1.02 * realtime['target_rate_hz']
    period = realtime['step_period_s']
    assert period['count'] == steps - 1            # between the steps after the first
    assert 0 < period['min'] <= period['mean'] <= period['max']
    # the periods between the steps fit in the wall time from /sim/start to the last step
    # (which adds the wait for the first step: 0.19 s once on a machine loaded 14 deep)
    assert period['mean'] * (steps - 1) <= realtime['wall_time_s'] + 1e-6
    assert realtime['period_jitter_s'] == period['std'] >= 0
    for role in ('leader', 'follower'):
        late, missing = realtime['late'][role], realtime['missing'][role]
        assert 0 <= late + missing <= steps
        assert realtime['late_fraction'][role] == late / steps
        assert realtime['missing_fraction'][role] == missing / steps
        assert realtime['rejected'][role] == 0
    # the controllers answered states without waiting for each other: the plant had an
    # answer for most steps (its own count; the starter's monitor, which matches its
    # readers over DDS while the run starts, heard 18 of 250 follower commands in one CI
    # run of 1 s, so its counts only show that it heard some)
    for role in ('leader', 'follower'):
        assert realtime['missing'][role] < steps / 2, realtime['missing']
    assert report['steps_received']['/leader/effort_command'] > 0
    assert report['steps_received']['/follower/effort_command'] > 0
    assert 'achieved rate' in result.stdout and 'late commands' in result.stdout
    # the verdict says what the timing was: degraded exactly when it left its bounds
    verdict = report['verdict']
    slow = realtime['achieved_rate_hz'] < (1 - RATE_TOLERANCE) * realtime['target_rate_hz']
    late = [role for role, fraction in realtime['missed_fraction'].items()
            if fraction > LATE_LIMIT]
    assert bool(verdict['timing_reasons']) == (slow or bool(late)), (verdict, realtime)
    assert all(any(role in reason for reason in verdict['timing_reasons']) for role in late)
    # what a step cost each process while the plant stepped, and the graph against its laws
    cpu = report['cpu']
    assert set(cpu['per_step_ms']) == {*report['node_cpu_s'], 'run_cell'}
    assert all(ms > 0 for ms in cpu['per_step_ms'].values()), cpu
    assert cpu['graph_per_step_ms'] == sum(cpu['per_step_ms'].values())
    assert cpu['steps'] == steps and cpu['graph_over_twin'] > 1.0
    assert cpu['twin_per_step_ms'] > 0 and report['rate_plan']['twin_step_cpu_ms'] > 0
    assert 'CPU per step' in result.stdout
    # the recorder kept up with what the monitor heard
    assert report['messages_recorded']['/leader/joint_states'] >= steps
    # what the estimator published is what its code gives offline over the recorded
    # inputs, to the bit, up to the estimate due at the last state (1 s: of the kinematics
    # three samples of 4 ms before, 0.988 s)
    offline = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'estimate_from_bag.py'),
                              str(tmp_path / 'run'), '--params-file', str(SCENARIO),
                              '-p', 'control_period:=0.004',
                              '--json', str(tmp_path / 'offline.json')],
                             capture_output=True, text=True, timeout=120)
    assert offline.returncode == 0, offline.stdout + offline.stderr
    live = json.loads((tmp_path / 'offline.json').read_text())['live']
    assert live['offline_at_same_stamp'] and live['max_parameter_difference'] == 0.0
    assert live['stamp_ns'] == 988_000_000


def test_a_rate_this_machine_cannot_keep_is_refused_before_any_node_starts(tmp_path):
    # five processes at 2 kHz (physics at 0.5 ms): several times the cores of this machine
    result = subprocess.run([sys.executable, str(SCRIPT), '--realtime', '--rate', '2000',
                             '-p', 'plant_simulator.dt:=0.0005', '--no-record',
                             '--report', str(tmp_path / 'run')],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 1, result.stdout + result.stderr
    said = result.stderr
    assert 'run_cell: refused: a step of the laws costs' in said, said
    assert 'five processes at 2000 Hz would take about' in said and '--keep-rate' in said
    assert not (tmp_path / 'run').exists()          # nothing started, nothing written
