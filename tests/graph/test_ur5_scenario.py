"""scenarios/ur5_pair.yaml: two example-robot-data UR5s carry a 2.5 kg bar, the load is identified.

The whole graph (five processes, lockstep, force compensation) runs 2 s of the scenario's
excitation; the report must show every node alive and exiting cleanly, the leader's error
and torque bounded, and the estimator's last estimate at the simulator's truth.
"""

import json
from pathlib import Path
import subprocess
import sys

import numpy as np

from dualarm_control.position_control import DELTA_PAPER

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'scripts' / 'run_cell.py'
SCENARIO = ROOT / 'ros2_ws' / 'src' / 'dualarm_control' / 'scenarios' / 'ur5_pair.yaml'


def test_every_key_of_the_scenario_is_one_its_node_declares():
    """A misspelled key would be dropped by rclpy without a word: check them all here."""
    from dualarm_control.config import resolve
    from dualarm_sim.scenario_check import node_parameters, node_section

    for node in ('plant_simulator', 'leader_position_controller', 'follower_force_controller',
                 'compensation_supervisor', 'load_estimator'):
        specs = node_parameters()[node]          # what the node declares
        section = node_section(SCENARIO, node)
        assert section, node
        resolve(specs, section)           # ConfigError naming an unknown or refused key


def test_the_ur5_pair_closes_its_chain_far_from_singularities():
    """The plant's start: the follower's inverse kinematics closes the chain at q_i."""
    from dualarm_sim.plant import DualArmPlant
    from dualarm_sim.scenario_check import node_section
    from dualarm_sim.simulator_parameters import simulator_settings

    values = node_section(SCENARIO, 'plant_simulator')
    settings = simulator_settings(values)
    plant = DualArmPlant(settings.plant)
    assert plant.reset(np.asarray(settings.leader_initial_q)) < 1e-9
    for role in ('leader', 'follower'):
        arm, q = plant.arms[role], plant.state.arms[role].q
        assert arm.nv == 6 and 'shoulder_pan' in arm.joint_names[0]
        # well away from singular: UR5's Jacobian singular values span 0.25 ... 1.85 here
        assert np.linalg.svd(arm.jacobian(q), compute_uv=False)[-1] > 0.2, role
        low, high = arm.position_limits
        assert np.min(np.minimum(q - low, high - q)) > 1.0, role     # [rad]
        # holding the bar at rest, with the plant's minimum-norm split of its weight
        assert np.max(np.abs(plant.holding_torques()[role]) / arm.torque_limits) < 0.3
    # the symmetric layout: the follower holds the bar with the leader's own joint angles
    np.testing.assert_allclose(plant.state.arms['follower'].q, settings.leader_initial_q,
                               atol=1e-5)
    # every node of the scenario models the same two arms where the plant has them, by
    # the plant's names (the cell's /** section says each once)
    for node, roles in (('leader_position_controller', ('leader',)),
                        ('follower_force_controller', ('follower',)),
                        ('compensation_supervisor', ('leader', 'follower')),
                        ('load_estimator', ('leader', 'follower'))):
        section = node_section(SCENARIO, node)
        for role in roles:
            for key in ('arm', 'base_xyz', 'base_rpy'):
                assert section[f'{role}_{key}'] == values[f'{role}_{key}'], (node, key)
            assert section[f'{role}_arm'] == 'ur5', node


def test_the_ur5_pair_runs_stably_and_the_load_is_identified(tmp_path):
    result = subprocess.run([sys.executable, str(SCRIPT), '--scenario', 'ur5_pair',
                             '--duration', '2', '--no-record', '--report', str(tmp_path)],
                            capture_output=True, text=True, timeout=300)
    # the leader's error passes delta (the 0.1 mm of the paper's PUMA) while the bar comes
    # off its fixture: a true run, and a degraded one (exit 3)
    assert result.returncode == 3, result.stdout + result.stderr
    report = json.loads((tmp_path / 'report.json').read_text())
    assert report['ok'] and report['failure'] is None
    assert report['verdict']['verdict'] == 'degraded', report['verdict']
    assert Path(report['scenario']).name == 'ur5_pair.yaml'
    assert report['steps'] == 2000
    assert all(code == 0 for code in report['exit_codes'].values()), report['exit_codes']
    assert all(count == 2000 for count in report['steps_received'].values())
    # no command refused, no step taken without both (a lockstep timeout); a late answer to
    # a resent state 0 may count as stale, harmlessly
    counters = report['plant_status']['counters']
    assert report['plant_status']['finished'], report['plant_status']
    assert not any(counters[f'{role}_{kind}'] for role in ('leader', 'follower')
                   for kind in ('rejected', 'missed', 'late')), counters
    # lifted off its fixture with the wrists' measured weight fed forward, the leader's error
    # stays within issue 19's 3 delta (measured 0.243 mm, 2.4 delta, at 0.58 s)
    assert report['leader_position_error_max_m'] <= 3 * DELTA_PAPER
    assert report['leader_torque_over_limit_max'] < 0.5            # measured 0.26
    assert report['leader_steps_at_torque_limit'] == 0
    # the estimate after 1.4 s of excitation (from 0.6 s, the fixture let go), noisy and
    # offset sensors: the targets (mass 0.5 %, CoM 2 mm, inertia 5 %); measured
    # 0.13 %, 0.13 mm, 2.3 %
    estimate, truth = report['load_estimate'], report['load_truth']
    assert truth['mass_kg'] == 2.5 and estimate['frame_id'] == truth['frame_id']
    # 1296 when it kept up; nothing waits for the estimator, so under load it may lose some
    assert estimate['samples'] >= 1200
    assert 'converged' in result.stdout
    errors = report['load_estimate_error']
    assert errors['mass_rel'] < 5e-3, errors
    assert errors['com_mm'] < 2.0, errors
    assert errors['inertia_rel'] < 0.05, errors
