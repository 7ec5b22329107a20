#!/usr/bin/env python3
"""Print the project's speed figures and write them as JSON.

    python scripts/bench.py [--quick] [--json out/bench.json] [--only core,graph]
                            [--graph-duration S] [--repeats N] [--env KEY=VALUE ...]
                            [--baseline GIT_REF]

Each figure is the median of repeats, measured in this one run (compare ratios, not
absolute numbers, across machines; on a shared machine compare runs made back to back).
--quick takes about 3 minutes. The figures: the whole graph's
(dualarm_sim/benchmarks/graph_benchmarks.py), the core's, in this process
(dualarm_sim/benchmarks/core_benchmarks.py), and the twin's CPU per control step, each
checkout in turn (dualarm_sim/benchmarks/twin_benchmarks.py).

--baseline GIT_REF measures the same figures of another commit (e.g. the one before a
change) in the same run, in a git worktree (dualarm_sim/benchmarks/baseline_checkout.py).
The JSON gets ``baseline`` (its figures) and ``speedup`` (current over baseline for rates,
baseline over current for times).

--env KEY=VALUE goes to the graph's processes, e.g. DUALARM_EXECUTOR=single (rclpy's
SingleThreadedExecutor instead of the EventsExecutor, see transport/runner.py),
DUALARM_CDR=rclpy (rclpy's message conversions on DDS instead of transport/cdr.py's codecs) or
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (the starter's default is its Fast DDS profile, UDP
on 127.0.0.1 under SYSTEM_DEFAULT; under LOCALHOST rmw_fastrtps would add shared memory).
"""

import argparse
import json
import os
from pathlib import Path
import subprocess
import time

from dualarm_sim.benchmarks.baseline_checkout import Checkout, baseline_core
from dualarm_sim.benchmarks.bench_figures import print_figures, speedups
from dualarm_sim.benchmarks.core_benchmarks import core_figures
from dualarm_sim.benchmarks.graph_benchmarks import graph_figures
from dualarm_sim.benchmarks.twin_benchmarks import twin_figures

ROOT = Path(__file__).resolve().parents[1]
GROUPS = ('core', 'graph')


def main() -> None:
    """Run the benchmarks, print the table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer, shorter repeats '
                        '(under 2 minutes without --baseline)')
    parser.add_argument('--json', type=Path, default=Path('out/bench.json'),
                        help='where to write the figures (default: out/bench.json)')
    parser.add_argument('--only', default=','.join(GROUPS),
                        help=f'comma-separated groups to run, of {GROUPS} (default: all)')
    parser.add_argument('--repeats', type=int, default=None,
                        help='repeats of each figure (default: 3 quick, else 7; the graph '
                             'runs 1 quick, else 3)')
    parser.add_argument('--graph-duration', type=float, default=None,
                        help='simulated seconds of each graph run (default 1 quick, else 2)')
    parser.add_argument('--env', action='append', default=[], metavar='KEY=VALUE',
                        help="an environment variable for the graph's processes")
    parser.add_argument('--baseline', metavar='GIT_REF', default=None,
                        help='also measure this commit, in the same run (e.g. the one before '
                             'a change), and print the speed-ups')
    args = parser.parse_args()
    groups = [g for g in args.only.split(',') if g]
    unknown = sorted(set(groups) - set(GROUPS))
    if unknown:
        parser.error(f'unknown groups {unknown}; known: {GROUPS}')
    env = dict(os.environ)
    for item in args.env:
        key, _, value = item.partition('=')
        if not key or not _:
            parser.error(f'--env takes KEY=VALUE, got {item!r}')
        env[key] = value
    checkouts = [Checkout(ROOT)]
    if args.baseline is not None:
        try:
            checkouts.append(Checkout.baseline(args.baseline, ROOT))
        except subprocess.CalledProcessError as error:
            parser.error(f'cannot check out and build --baseline {args.baseline}: '
                         f'{error.stderr or error}')
    figures: dict = {}
    old: dict = {}
    start = time.monotonic()
    if 'core' in groups:
        figures.update(core_figures(args.quick, args.repeats or (3 if args.quick else 7)))
        if len(checkouts) > 1:
            old.update(baseline_core(checkouts[1], args.quick, args.repeats))
        twin = twin_figures(args.repeats or (1 if args.quick else 3), checkouts)
        figures.update(twin[0])
        if len(checkouts) > 1:
            old.update(twin[1])
    if 'graph' in groups:
        graph = graph_figures(args.graph_duration or (1.0 if args.quick else 2.0),
                              args.repeats or (1 if args.quick else 3), env, checkouts)
        figures.update(graph[0])
        if len(checkouts) > 1:
            old.update(graph[1])
        figures['graph_environment'] = {item.partition('=')[0]: item.partition('=')[2]
                                        for item in args.env}
    if len(checkouts) > 1:
        figures['baseline'] = {'ref': checkouts[1].ref, 'figures': old}
        figures['speedup'] = speedups(figures, old)
    figures['bench_wall_s'] = time.monotonic() - start
    print_figures(figures, old, figures.get('speedup', {}))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(figures, indent=2) + '\n')
    print(f'written: {args.json}')


if __name__ == '__main__':
    main()
