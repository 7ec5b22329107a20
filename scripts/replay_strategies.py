#!/usr/bin/env python3
"""Replay one recorded run's inputs through every supervisor strategy, offline.

    python scripts/replay_strategies.py BAG [--params-file SCENARIO] [--strategies ...]
                                        [--json OUT] [--plot OUT.png]

Reads the supervisor's inputs from an MCAP bag of a lockstep run (both arms' joint
states and wrist readings, the leader's reference and tracking, /load_estimate) in the
order they were recorded, joins them by stamp as the node does (exchange.StampJoin) and
steps a fresh Supervisor per strategy (built from the compensation_supervisor section of
--params-file, the run's scenario, as the node builds it; without it, from the parameters
the bag says the live node ran with). Open loop: every strategy
answers the same recorded states, so this shows what each would have asked of the arms,
not what the arms would then have done (for that, scripts/compare_strategies.py runs the
closed loop). The recorded strategy's answers must equal the bag's
/follower/compensation_wrench and /leader/feedforward_wrench: the script says whether they
do.
"""

import argparse
import json
from pathlib import Path
import sys

import numpy as np

from dualarm_control.config import ConfigError, resolve
from dualarm_control.supervisor import STRATEGIES, supervisor_parameters
from dualarm_sim.bringup.bag import bag_file, read_run
from dualarm_sim.bringup.offline.supervisor_replay import agreement, figures, replay
from dualarm_sim.scenario_check import scenario_sections

# the supervisor's parameters renamed since: the old name a bag may hold -> the new
RENAMED = {'leader_gravity': 'gravity'}


def _plot(result: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for strategy, steps in result['steps'].items():
        if not steps:
            continue
        t = np.array([s for s, _, _ in steps]) * 1e-9
        top.plot(t, [np.linalg.norm(f[:3]) for _, f, _ in steps], label=strategy, lw=1)
        bottom.plot(t, [np.linalg.norm(ff[:3]) for _, _, ff in steps], label=strategy, lw=1)
    top.set_ylabel('follower asked |f| [N]')
    bottom.set_ylabel('leader feed-forward |f| [N]')
    bottom.set_xlabel('t [s]')
    top.legend(fontsize=8)
    top.set_title('one recorded run, every strategy (open loop)')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> int:
    """Parse, replay, print, write."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('bag', type=Path, help="a lockstep run's bag: its folder or .mcap file")
    parser.add_argument('--params-file', type=Path, default=None,
                        help="the run's scenario (its compensation_supervisor section); "
                             'default: the node defaults')
    parser.add_argument('--strategies', nargs='+', default=list(STRATEGIES),
                        choices=STRATEGIES)
    parser.add_argument('--json', type=Path, default=None)
    parser.add_argument('--plot', type=Path, default=None)
    args = parser.parse_args()
    try:
        args.bag = bag_file(args.bag)              # a bag folder's .mcap, or the file
    except FileNotFoundError as error:
        print(f'replay_strategies: {error}', file=sys.stderr)
        return 1
    run = read_run(args.bag) if args.params_file is None else None
    recorded = (run or {}).get('parameters', {}).get('compensation_supervisor')
    for old, new in RENAMED.items():          # a bag recorded before a parameter's rename
        if recorded and old in recorded and new not in recorded:
            recorded[new] = recorded.pop(old)
    try:
        section = (scenario_sections(args.params_file).get('compensation_supervisor', {})
                   if args.params_file is not None else
                   {k: v for k, v in (recorded or {}).items()
                    if k in {spec.name for spec in supervisor_parameters()}})
        values = resolve(supervisor_parameters(), section)
    except (ConfigError, OSError) as error:
        print(f'replay_strategies: {error}', file=sys.stderr)
        return 2
    if args.params_file is None:
        print("replay_strategies: the live supervisor's parameters, from the bag" if recorded
              else 'replay_strategies: the bag does not say its parameters and no '
                   '--params-file: the supervisor defaults (the paper cell)', file=sys.stderr)
    result = replay(args.bag, values, args.strategies)
    recorded_strategy = values['strategy']
    report = {'bag': str(args.bag), 'recorded_strategy': recorded_strategy,
              'strategies': {s: figures(steps) for s, steps in result['steps'].items()}}
    if recorded_strategy in result['steps']:
        report['recorded_strategy_agreement'] = agreement(result['steps'][recorded_strategy],
                                                          result['recorded'])
    for strategy, row in report['strategies'].items():
        if row['steps']:
            print(f"{strategy:20s} {row['steps']} steps; follower asked |f| max "
                  f"{row['follower_force_max_n']:.2f} N, |n| {row['follower_moment_max_nm']:.2f}"
                  f" N m; leader feed-forward |f| {row['leader_force_max_n']:.2f} N, |n| "
                  f"{row['leader_moment_max_nm']:.2f} N m")
    check = report.get('recorded_strategy_agreement')
    if check:
        print(f"{recorded_strategy} replayed against the bag's wrenches: "
              f"{check['steps_compared']} steps, largest difference {check['max_difference']}")
    if args.json is not None:
        args.json.write_text(json.dumps(report, indent=1) + '\n')
    if args.plot is not None:
        _plot(result, args.plot)
    return 0


if __name__ == '__main__':
    sys.exit(main())
