#!/usr/bin/env python3
"""Compare the strategies: every scenario under every strategy in the twin, one table.

    python scripts/compare_strategies.py [--scenarios ...] [--strategies ...] [--jobs 2]
                                         [--physics pinocchio|mujoco]
                                         [--json docs/strategies.json]
                                         [--markdown docs/strategies.md README.md]
                                         [--figures docs/figures]
                                         [--against docs/strategies.json]

Runs dualarm_sim.comparison (lockstep, each scenario's own duration: the graph's runs to the
bit; and each again in the twin under the 250 Hz five-process graph's measured timing, the
realtime columns), prints the table, writes the JSON, rewrites the table between the markers
``<!-- strategies: begin`` ... ``<!-- strategies: end -->`` of each markdown file, and
draws one figure per scenario (eps and the leader's torque ratio over time, the
strategies overlaid). With ``--physics mujoco`` the plant is MuJoCo's (docs/physics.md) and
the markers are ``<!-- strategies on mujoco: begin`` ... ``<!-- strategies on mujoco: end
-->``; ``--against`` a pinocchio JSON also rewrites the figures that part by more than 10 %
between ``<!-- physics differences: begin`` ... ``<!-- physics differences: end -->``.
"""

import argparse
import json
from multiprocessing import Pool
from pathlib import Path
import sys

from dualarm_sim.bringup.starter.install_paths import scenario_path
from dualarm_sim.comparison import (
    DIFFERENCES,
    SCENARIOS,
    STRATEGIES,
    Row,
    compare,
    difference_table,
    differences,
    markers,
    replace_between,
    table,
)


def _one(job):
    scenario, strategy, physics = job
    return compare(scenario, strategy, scenario_path(scenario), physics)


def _figure(scenario: str, runs: list, delta: float, path: Path, physics: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for row, series in runs:
        top.plot(series.time, series.eps / delta, label=row.strategy, lw=1)
        bottom.plot(series.time, series.leader_ratio, label=row.strategy, lw=1)
    top.axhline(1.0, color='k', ls=':', lw=0.8)
    top.set_ylabel('eps / delta')
    top.set_yscale('log')
    bottom.axhline(1.0, color='k', ls=':', lw=0.8)
    bottom.set_ylabel('leader torque / limit, max')
    bottom.set_xlabel('t [s]')
    top.legend(fontsize=8)
    top.set_title(f'{scenario}: the strategies in the twin (lockstep, {physics} physics)')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> int:
    """Run, print, write."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenarios', nargs='+', default=list(SCENARIOS))
    parser.add_argument('--strategies', nargs='+', default=list(STRATEGIES))
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--physics', choices=('pinocchio', 'mujoco'), default='pinocchio')
    parser.add_argument('--against', type=Path, default=None,
                        help="a pinocchio run's JSON: list where this run's figures part")
    parser.add_argument('--json', type=Path, default=None)
    parser.add_argument('--markdown', type=Path, nargs='*', default=[])
    parser.add_argument('--figures', type=Path, default=None)
    args = parser.parse_args()
    jobs = [(s, st, args.physics) for s in args.scenarios for st in args.strategies]
    with Pool(args.jobs) as pool:
        results = pool.map(_one, jobs)
    rows = [row for row, _ in results]
    text = table(rows)
    print(text)
    if args.json is not None:
        args.json.write_text(json.dumps([r.as_dict() for r in rows], indent=1) + '\n')
    begin, end = markers(args.physics)
    found = None
    if args.against is not None:
        found = difference_table(differences(
            [Row(**row) for row in json.loads(args.against.read_text())], rows))
        print(found)
    for path in args.markdown:
        written = replace_between(path.read_text(), begin, end, text)
        if found is not None:
            written = replace_between(written, *DIFFERENCES, found)
        path.write_text(written)
    if args.figures is not None:
        from dualarm_sim.scenario_check import node_section
        args.figures.mkdir(parents=True, exist_ok=True)
        for scenario in args.scenarios:
            runs = [r for r in results if r[0].scenario == scenario]
            leader = node_section(scenario_path(scenario), 'leader_position_controller')
            delta = float(leader.get('position_error_bound', 0.004 * 0.0254))
            suffix = '' if args.physics == 'pinocchio' else f'_{args.physics}'
            _figure(scenario, runs, delta,
                    args.figures / f'strategies_{scenario}{suffix}.png', args.physics)
    return 0


if __name__ == '__main__':
    sys.exit(main())
