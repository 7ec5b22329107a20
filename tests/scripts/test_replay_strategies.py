"""scripts/replay_strategies.py: one recorded run's inputs through every strategy, offline.

A lockstep run with Strategy 1 (its estimate arrives at 1.05 s and the split fades in) is
recorded; replayed, the recorded strategy gives the bag's own wrenches at every step to
the bit (the supervisor's code, the exchange protocol's join, the bag's estimate), and
every other strategy answers every step.
"""

import json
from pathlib import Path
import subprocess
import sys

from dualarm_control.supervisor import STRATEGIES

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / 'ros2_ws' / 'src' / 'dualarm_control' / 'scenarios' / 'paper_section4.yaml'


def test_the_recorded_strategy_replays_to_the_bit_and_every_other_answers(tmp_path):
    run = subprocess.run(
        [sys.executable, str(ROOT / 'scripts' / 'run_cell.py'), '--strategy', 'load_estimation',
         '--duration', '1.2', '--report', str(tmp_path)], capture_output=True, text=True,
        timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    scenario = tmp_path / 'scenario.yaml'
    text = SCENARIO.read_text().replace('strategy: force_compensation',
                                        'strategy: load_estimation')
    scenario.write_text(text)
    replay = subprocess.run(
        [sys.executable, str(ROOT / 'scripts' / 'replay_strategies.py'),
         str(tmp_path / 'run'), '--params-file', str(scenario), '--json',
         str(tmp_path / 'replay.json')], capture_output=True, text=True, timeout=300)
    assert replay.returncode == 0, replay.stdout + replay.stderr
    report = json.loads((tmp_path / 'replay.json').read_text())
    assert report['recorded_strategy'] == 'load_estimation'
    agreement = report['recorded_strategy_agreement']
    assert agreement == {'steps_compared': 1201, 'max_difference': 0.0}
    assert set(report['strategies']) == set(STRATEGIES)
    assert all(row['steps'] == 1201 for row in report['strategies'].values())
    figures = report['strategies']
    # Strategy 1 asked both arms for their shares once the load was known; none asked nothing
    assert figures['load_estimation']['leader_force_max_n'] > 0.1
    assert figures['none']['follower_force_max_n'] == 0.0
