"""scripts/estimate_from_bag.py over a run's bag gives the live estimator's estimate.

A short run of scenarios/estimation.yaml records everything, /load_estimate included; the
script runs the node's code over the recorded inputs, without a graph, and must reach the
live node's last estimate at the same stamp with the same samples, to the bit.
"""

import json
from pathlib import Path
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / 'ros2_ws' / 'src' / 'dualarm_control' / 'scenarios' / 'estimation.yaml'


def test_offline_estimate_equals_the_live_one(tmp_path):
    run = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'run_cell.py'), '--scenario',
                          'estimation', '--duration', '1.5', '--report', str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    # the excitation takes the leader's error past delta: a degraded run (exit 3)
    assert run.returncode == 3, run.stdout + run.stderr
    report = json.loads((tmp_path / 'report.json').read_text())
    offline = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'estimate_from_bag.py'),
                              str(tmp_path / 'run'), '--params-file', str(SCENARIO),
                              '--json', str(tmp_path / 'offline.json')],
                             capture_output=True, text=True, timeout=120)
    assert offline.returncode == 0, offline.stdout + offline.stderr
    result = json.loads((tmp_path / 'offline.json').read_text())
    live = report['load_estimate']
    assert result['live']['offline_at_same_stamp']
    assert result['live']['max_parameter_difference'] == 0.0
    # the report holds the last estimate the starter heard; the bag may hold one more (the
    # node publishes again when it stops): the offline run reaches both
    assert result['samples'] >= live['samples'] > 1300
    assert result['live']['samples'] == result['samples']
    assert result['com_frame'] == 'follower_ft_sensor'
    assert set(result) >= {'mass_kg', 'com_m', 'inertia_kgm2', 'std', 'condition_number',
                           'samples', 'status'}
    assert abs(result['mass_kg'] - 4.0) < 0.02           # 1.5 s: the ramp-in only
    assert 'mass' in offline.stdout and 'kg' in offline.stdout


def test_a_missing_bag_and_a_bad_parameter_are_named(tmp_path):
    script = str(ROOT / 'scripts' / 'estimate_from_bag.py')
    missing = subprocess.run([sys.executable, script, str(tmp_path / 'none.mcap')],
                             capture_output=True, text=True, timeout=60)
    assert missing.returncode == 1 and 'no such bag' in missing.stderr
    bag = ROOT / 'bags' / 'sample'
    bad = subprocess.run([sys.executable, script, str(bag), '-p', 'forgetting:=2.0'],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and 'forgetting' in bad.stderr
