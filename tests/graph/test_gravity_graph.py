"""With gravity, as a cell meets its load (issue 19): the graph lifts the bar off its fixture
and carries it within the bound, for longer than its path.

heavy_gravity, 15 s (the paper's path decelerates into its joint boundaries at about 4 s
and holds), composed in lockstep: the same run to the bit as five processes and as the
twin (dualarm_sim.closed_loop). From the first step: eps <= 3 delta, no torque at or past
a limit; the run's figures equal the twin's; the converged estimates know their error.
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
SCENARIO = ROOT / 'ros2_ws' / 'src' / 'dualarm_control' / 'scenarios' / 'heavy_gravity.yaml'
DURATION = 15.0   # [s]


def test_a_15_s_heavy_gravity_run_carries_the_bar_within_three_delta(tmp_path):
    result = subprocess.run(
        [sys.executable, str(ROOT / 'scripts' / 'run_cell.py'), '--scenario', str(SCENARIO),
         '--duration', str(DURATION), '--composed', '--report', str(tmp_path)],
        capture_output=True, text=True, timeout=900)
    # eps passes delta while the bar comes off its fixture: degraded (exit 3), not failed
    assert result.returncode == 3, result.stdout + result.stderr
    report = json.loads((tmp_path / 'report.json').read_text())
    assert report['ok'] and report['steps'] == int(DURATION * 1000)
    assert report['verdict']['protective_stop'] is None
    assert report['leader_position_error_max_m'] <= 3 * DELTA_PAPER
    assert report['leader_torque_over_limit_max'] <= 1.0
    assert report['leader_steps_at_torque_limit'] == 0
    twin = run_scenario(scenario_values(SCENARIO), duration=DURATION)
    assert report['leader_position_error_max_m'] == twin['leader_position_error_max_m']
    assert report['leader_torque_over_limit_max'] == twin['leader_torque_over_limit_max']
    assert as_the_twin_says_it(report['verdict']) == twin['verdict']

    # no spike once the path holds still: the leader's tracking from 5 s to the end
    late_eps, late_ratio, steps = 0.0, 0.0, 0
    with open(bag_file(tmp_path / 'run'), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, _, _, tracking in reader.iter_decoded_messages(topics=['/leader/tracking']):
            t = tracking.header.stamp.sec + tracking.header.stamp.nanosec * 1e-9
            if t >= 5.0:
                steps += 1
                late_eps = max(late_eps, tracking.position_error_norm)
                late_ratio = max(late_ratio, max(
                    abs(tau) / limit for tau, limit in zip(tracking.torque_required,
                                                          tracking.torque_limit,
                                                          strict=True)))
    assert steps == int((DURATION - 5.0) * 1000) + 1           # states 5 s to 15 s, both in
    assert late_eps <= DELTA_PAPER and late_ratio <= 1.0

    # item 5: the published estimates' errors against their std, the plant's load the truth
    z = converged_z(tmp_path / 'run', SCENARIO)
    assert len(z) >= 50 and np.max(np.abs(z[:, 0])) <= 3.0
    assert np.mean(np.abs(z) <= 3.0) >= 0.95
