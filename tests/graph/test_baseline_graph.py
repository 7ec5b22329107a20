"""The baseline strategy wrench_feedforward on the real graph, five processes in lockstep.

The supervisor now also takes the leader's wrist reading (/leader/wrench); the graph must
give its twin's figures to the bit (dualarm_sim.closed_loop.run_scenario), as every
strategy does.
"""

import json
from pathlib import Path
import subprocess
import sys

from graph_verdict import as_the_twin_says_it

from dualarm_sim.closed_loop import run_scenario, scenario_values

ROOT = Path(__file__).resolve().parents[2]
LIFT = ROOT / 'ros2_ws' / 'src' / 'dualarm_control' / 'scenarios' / 'lift_and_carry.yaml'
DURATION = 1.0   # [s]: the fixture hands the bar over in the first 0.5 s


def test_the_graph_feeds_the_measured_wrench_forward_as_its_twin_does(tmp_path):
    result = subprocess.run(
        [sys.executable, str(ROOT / 'scripts' / 'run_cell.py'), '--scenario', str(LIFT),
         '--strategy', 'wrench_feedforward', '--duration', str(DURATION), '--no-record',
         '--report', str(tmp_path)], capture_output=True, text=True, timeout=600)
    report = json.loads((tmp_path / 'report.json').read_text())
    twin = run_scenario(scenario_values(LIFT), duration=DURATION,
                        strategy='wrench_feedforward')
    assert report['strategy'] == 'wrench_feedforward'
    assert as_the_twin_says_it(report['verdict']) == twin['verdict']
    assert result.returncode == {'within_bounds': 0, 'degraded': 3}[
        twin['verdict']['verdict']], result.stdout + result.stderr
    assert report['leader_torque_over_limit_max'] == twin['leader_torque_over_limit_max']
    assert report['leader_position_error_max_m'] == twin['leader_position_error_max_m']
    # the bar's weight measured and shared: the leader well inside its limits
    assert report['leader_torque_over_limit_max'] < 0.6
