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

from dualarm_control.nodes.cell import scenario_path
from dualarm_control.supervisor import STRATEGIES
from dualarm_sim.closed_loop import scenario_values
from dualarm_sim.margin import EPS_ALLOWANCE, EPS_TOLERANCE, RATIO_TOLERANCE, SCALES, sweep
from dualarm_sim.timing import fitted_model

SCENARIOS = ('paper_section4', 'lift_and_carry', 'heavy_gravity', 'ur5_pair')
BEGIN, END = '<!-- margin: begin', '<!-- margin: end -->'


def _one(job):
    scenario, strategy, model_name, duration = job
    values = scenario_values(scenario_path(scenario))
    result = sweep(values, strategy, fitted_model(model_name), SCALES, duration=duration)
    return {'scenario': scenario, **result}


def table(results: list[dict], model) -> str:
    """Return the markdown table of the sweeps."""
    p99 = model.leader.percentile(99) * 1e3
    lines = [f"Timing model: {model.source}; the leader's latency p99 at 1x: {p99:.2f} ms. "
             f'Holds: ratio within {RATIO_TOLERANCE:.0%}, eps within {EPS_TOLERANCE:.0%} + '
             f"{EPS_ALLOWANCE * 1e3:g} mm, and lockstep's verdict, for both seeds.", '',
             '| scenario | strategy | lockstep: ratio; eps; verdict | at 1x: ratio; eps; late '
             '(L/F) | holds to | first fails at |', '|---|---|---|---|---|---|']
    for r in results:
        lock = r['lockstep']
        one = next(row for row in r['runs'] if row['scale'] == 1.0)
        held, fails = r['holds_to'], r['fails_at']
        held_text = ('-' if held is None else
                     f"x{held['scale']:g} (p99 {held['leader_latency_p99_s'] * 1e3:.1f} ms)")
        fail_text = (f'beyond x{SCALES[-1]:g}' if fails is None else
                     f"x{fails['scale']:g} (p99 {fails['leader_latency_p99_s'] * 1e3:.1f} ms):"
                     f" {fails['ratio']:.3f}; {fails['eps_m'] * 1e3:.3f} mm; {fails['verdict']}")
        lines.append(
            f"| {r['scenario']} | {r['strategy']} | {lock['ratio']:.3f}; "
            f"{lock['eps_m'] * 1e3:.3f} mm; {lock['verdict']} | {one['ratio']:.3f}; "
            f"{one['eps_m'] * 1e3:.3f} mm; {one['late']['leader']}/{one['late']['follower']}"
            f" {'' if one['holds'] else '(fails)'} | {held_text} | {fail_text} |")
    return '\n'.join(lines) + '\n'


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
