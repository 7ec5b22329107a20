"""Strategy 1 end to end on the real graph: estimate the paper's load, then share it.

Five processes over DDS in lockstep (scripts/run_cell.py --strategy load_estimation): the
estimator's converged estimate reaches the supervisor, which splits the load's wrench
between the follower (force control) and the leader (feed-forward). The same scenario run
through every node's law in one Python loop (dualarm_sim.closed_loop.run_scenario) must
give the graph's figures to the bit: the graph adds transport, not behaviour.
"""

import json
from pathlib import Path
import subprocess
import sys

from estimate_errors import converged_z
from graph_verdict import as_the_twin_says_it
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np

from dualarm_control.position_control import DELTA_PAPER
from dualarm_sim.bringup.bag import bag_file
from dualarm_sim.closed_loop import run_scenario, scenario_values

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / 'ros2_ws' / 'src' / 'dualarm_control' / 'scenarios' / 'paper_section4.yaml'
DURATION = 1.5   # [s]: the estimate is taken at 1.05 s, the handover ends 0.2 s later


def test_the_graph_estimates_the_load_then_shares_it(tmp_path):
    result = subprocess.run(
        [sys.executable, str(ROOT / 'scripts' / 'run_cell.py'), '--scenario', str(SCENARIO),
         '--strategy', 'load_estimation', '--duration', str(DURATION), '--report',
         str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    report = json.loads((tmp_path / 'report.json').read_text())
    assert report['ok'] and report['strategy'] == 'load_estimation'

    twin = run_scenario(scenario_values(SCENARIO), duration=DURATION,
                        strategy='load_estimation')
    none = run_scenario(scenario_values(SCENARIO), strategy='none')
    assert report['leader_torque_over_limit_max'] == twin['leader_torque_over_limit_max']
    assert report['leader_position_error_max_m'] == twin['leader_position_error_max_m']
    assert report['leader_torque_over_limit_max'] < 0.6
    assert none['leader_torque_over_limit_max'] > 1.5       # without it joint 6 saturates

    # the supervisor's status tells when the load became known and how it was shared
    known, handover, leader_lift = None, [], []
    with open(bag_file(tmp_path / 'run'), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, _, _, status in reader.iter_decoded_messages(topics=['/compensation/status']):
            t = status.header.stamp.sec + status.header.stamp.nanosec * 1e-9
            if status.load_known and known is None:
                known = t
                assert abs(status.load_mass - 8.0) < 0.08
            if status.load_known:
                handover.append(status.handover)
                leader_lift.append(status.leader_feedforward_wrench.force)
                assert status.distribution_feasible
                assert status.distribution_min_margin > 0
    assert known is not None and abs(known - twin['load_known_at_s']) < 1e-9
    assert handover[0] < 0.01 and handover[-1] == 1.0
    # gravity is neglected here (the paper's case): the leader's share of the force is of
    # the load's inertia, 8 kg times the path's ~0.1 m/s^2
    assert max(abs(f.x) + abs(f.y) + abs(f.z) for f in leader_lift) > 0.3


LIFT = ROOT / 'ros2_ws' / 'src' / 'dualarm_control' / 'scenarios' / 'lift_and_carry.yaml'


def test_with_gravity_the_graph_shares_the_bar_that_saturates_the_leader_alone(tmp_path):
    """The issue's case: 8 kg with gravity along the transport, no leader joint at a limit.

    The scenario's whole run goes in-process for Strategy 1 and the leader alone; the graph
    runs its first 2 s (the estimate is taken at 1.45 s) and must match the in-process twin
    to the bit. Lifted off its fixture with the wrists' measured weight fed forward, eps
    stays within issue 19's 3 delta, and within delta once the load is known.
    """
    values = scenario_values(LIFT)
    alone = run_scenario(values, strategy='none')
    shared = run_scenario(values, strategy='load_estimation')
    assert alone['leader_torque_over_limit_max'] > 1.0          # joint 5 past 19 N m
    assert shared['leader_torque_over_limit_max'] < 0.9
    assert shared['leader_position_error_max_m'] <= 3 * DELTA_PAPER
    assert shared['leader_position_error_max_m_load_known'] <= 1.1 * DELTA_PAPER
    # the leader's smooth path (no ringing of the chain) identifies all ten parameters at
    # about 1.45 s: the graph's 2 s run sees the estimate arrive and the handover begin
    assert shared['load_known_at_s'] is not None and shared['load_known_at_s'] < 2.0
    assert abs(shared['final_estimate'].mass - 8.0) < 0.04
    result = subprocess.run(
        [sys.executable, str(ROOT / 'scripts' / 'run_cell.py'), '--scenario', str(LIFT),
         '--strategy', 'load_estimation', '--duration', '2.0', '--report', str(tmp_path)],
        capture_output=True, text=True, timeout=600)
    # the leader's error passes delta (1.9 times) while the bar is lifted: the run is
    # degraded (exit 3), as its twin says
    assert result.returncode == 3, result.stdout + result.stderr
    report = json.loads((tmp_path / 'report.json').read_text())
    assert report['strategy'] == 'load_estimation'
    twin = run_scenario(values, duration=2.0)
    assert as_the_twin_says_it(report['verdict']) == twin['verdict']
    assert twin['verdict']['verdict'] == 'degraded'
    assert report['leader_torque_over_limit_max'] == twin['leader_torque_over_limit_max']
    assert report['leader_position_error_max_m'] == twin['leader_position_error_max_m']
    assert report['leader_position_error_max_m'] <= 3 * DELTA_PAPER

    # every converged estimate the graph published knows its mass's error (issue 19, item 5)
    z = converged_z(tmp_path / 'run', LIFT)
    assert len(z) >= 3 and np.max(np.abs(z[:, 0])) <= 3.0
