#!/usr/bin/env python3
"""Sweep the plant's model error: how much of it each strategy takes within its bounds.

    python scripts/model_error_sweep.py [--quick] [--scenarios ...] [--strategies ...]
                                        [--spreads ...] [--seeds N]
                                        [--json OUT.json] [--markdown docs/strategies.md]

Runs dualarm_sim.model_error_sweep (the twin in lockstep, each scenario's own duration,
one run at a time), prints the tables and rewrites them between the markers
``<!-- model_error: begin`` ... ``<!-- model_error: end -->`` of each markdown file.
``--quick``: spreads 0, 0.2 and 0.5, one seed.
"""

import argparse
import json
from pathlib import Path
import sys
import time

from dualarm_sim.bringup.starter.install_paths import scenario_path
from dualarm_sim.comparison import STRATEGIES, replace_between
from dualarm_sim.model_error_sweep import SCENARIOS, SEEDS, SPREADS, jobs, sweep, table

BEGIN, END = '<!-- model_error: begin', '<!-- model_error: end -->'


def main() -> int:
    """Run, print, write."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help='spreads 0, 0.2, 0.5 and one seed (unless given)')
    parser.add_argument('--scenarios', nargs='+', default=list(SCENARIOS))
    parser.add_argument('--strategies', nargs='+', default=list(STRATEGIES))
    parser.add_argument('--spreads', nargs='+', type=float, default=None)
    parser.add_argument('--seeds', type=int, default=None,
                        help=f'model_error_seed 0 .. N-1 per spread > 0 (default {len(SEEDS)})')
    parser.add_argument('--json', type=Path, default=None)
    parser.add_argument('--markdown', type=Path, nargs='*', default=[])
    args = parser.parse_args()
    spreads = args.spreads or ([0.0, 0.2, 0.5] if args.quick else list(SPREADS))
    seeds = list(range(args.seeds if args.seeds is not None else 1 if args.quick
                       else len(SEEDS)))
    runs = jobs(args.scenarios, args.strategies, spreads, seeds)
    start = time.monotonic()

    def progress(run) -> None:
        print(f'[{time.monotonic() - start:6.0f} s] {run.scenario} {run.strategy} '
              f'spread {run.spread:g} seed {run.seed}: {run.eps_max_delta:.2f} delta, '
              f'{run.verdict}', file=sys.stderr, flush=True)

    results = sweep(runs, scenario_path, progress)
    text = table(results, spreads)
    print(text)
    print(f'{len(results)} runs in {time.monotonic() - start:.0f} s', file=sys.stderr)
    if args.json is not None:
        args.json.write_text(json.dumps([r.as_dict() for r in results], indent=1) + '\n')
    for path in args.markdown:
        path.write_text(replace_between(path.read_text(), BEGIN, END, text))
    return 0


if __name__ == '__main__':
    sys.exit(main())
