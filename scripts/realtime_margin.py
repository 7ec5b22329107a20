#!/usr/bin/env python3
"""The laws' margin against real timing: every scenario and strategy in the twin.

    python scripts/realtime_margin.py [--model processes_250hz] [--duration 4]
                                      [--json docs/realtime_margin.json]
                                      [--markdown docs/realtime.md]

For each scenario (paper_section4, lift_and_carry, heavy_gravity, ur5_pair) and strategy
(none, force_compensation, load_estimation, wrench_feedforward): the twin in lockstep at the
model's control period, then under the fitted timing model with every latency scaled
(dualarm_sim/margin.py), two seeds each. Prints the table, writes the JSON, and rewrites
the table between the markers of the markdown file (``<!-- margin: begin`` ...
``<!-- margin: end -->``).
"""

import argparse
import json
from multiprocessing import Pool
from pathlib import Path
import subprocess
import sys

from dualarm_control.supervisor import STRATEGIES
from dualarm_sim.bringup.starter.install_paths import scenario_path
from dualarm_sim.closed_loop import scenario_values
from dualarm_sim.margin import SCALES, sweep, table
from dualarm_sim.timing import fitted_model

SCENARIOS = ('paper_section4', 'lift_and_carry', 'heavy_gravity', 'ur5_pair')
BEGIN, END = '<!-- margin: begin', '<!-- margin: end -->'


def _one(job):
    scenario, strategy, model_name, duration = job
    values = scenario_values(scenario_path(scenario))
    result = sweep(values, strategy, fitted_model(model_name), SCALES, duration=duration)
    return {'scenario': scenario, **result}


def main() -> int:
    """Sweep, print, write."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--model', default='processes_250hz',
                        help='a timing model of dualarm_sim/timing_models (default: '
                             'processes_250hz)')
    parser.add_argument('--duration', type=float, default=None,
                        help="simulated seconds per run (default: each scenario's)")
    parser.add_argument('--scenarios', nargs='+', default=list(SCENARIOS))
    parser.add_argument('--strategies', nargs='+', default=list(STRATEGIES))
    parser.add_argument('--json', type=Path, default=None)
    parser.add_argument('--markdown', type=Path, default=None)
    parser.add_argument('--jobs', type=int, default=2)
    args = parser.parse_args()
    model = fitted_model(args.model)
    jobs = [(s, st, args.model, args.duration) for s in args.scenarios for st in args.strategies]
    with Pool(args.jobs) as pool:
        results = pool.map(_one, jobs)
    text = table(results, model)
    print(text)
    if args.json is not None:
        commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True,
                                text=True).stdout.strip()
        args.json.write_text(json.dumps({'commit': commit, 'model': args.model,
                                         'model_summary': model.summary(),
                                         'duration': args.duration, 'scales': SCALES,
                                         'results': results}, indent=1) + '\n')
    if args.markdown is not None:
        content = args.markdown.read_text()
        start, end = content.index(BEGIN), content.index(END)
        start = content.index('\n', start) + 1
        args.markdown.write_text(content[:start] + text + content[end:])
    return 0


if __name__ == '__main__':
    sys.exit(main())
