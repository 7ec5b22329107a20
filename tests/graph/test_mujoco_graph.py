"""The graph on MuJoCo physics: the four other nodes unchanged, the plant on another engine.

paper_section4 with ``-p plant_simulator.physics:=mujoco``, 1 s composed in lockstep: the
run stays within its bounds, says it ran on MuJoCo (summary, report, /sim/status), and
gives the twin's figures on MuJoCo to the bit (the composed lockstep graph and the twin run
the same laws on the same plant); the load estimate is the truth's within the targets.
"""

import json
from pathlib import Path
import subprocess
import sys

from dualarm_control.position_control import DELTA_PAPER
from dualarm_sim.closed_loop import run_scenario, scenario_values

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / 'ros2_ws' / 'src' / 'dualarm_control' / 'scenarios' / 'paper_section4.yaml'
DURATION = 1.0   # [s]


def test_a_composed_lockstep_run_on_mujoco_is_within_bounds_and_the_twin_s(tmp_path):
    result = subprocess.run(
        [sys.executable, str(ROOT / 'scripts' / 'run_cell.py'), '--scenario', str(SCENARIO),
         '--duration', str(DURATION), '--composed', '--no-record', '--report', str(tmp_path),
         '-p', 'plant_simulator.physics:=mujoco'],
        capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'physics                      mujoco' in result.stdout
    report = json.loads((tmp_path / 'report.json').read_text())
    assert report['physics'] == 'mujoco' and report['plant_status']['physics'] == 'mujoco'
    assert report['verdict']['verdict'] == 'within_bounds'
    assert report['steps'] == int(DURATION * 1000)
    assert report['leader_position_error_max_m'] <= DELTA_PAPER
    assert report['leader_torque_over_limit_max'] <= 1.0
    values = scenario_values(SCENARIO)
    values['plant_simulator']['physics'] = 'mujoco'
    twin = run_scenario(values, duration=DURATION)
    assert report['leader_position_error_max_m'] == twin['leader_position_error_max_m']
    assert report['leader_torque_over_limit_max'] == twin['leader_torque_over_limit_max']
    errors = report['load_estimate_error']
    assert errors['mass_rel'] < 0.005 and errors['com_mm'] < 2.0
