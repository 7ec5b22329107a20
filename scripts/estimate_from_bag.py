#!/usr/bin/env python3
"""Estimate the load from a recorded MCAP bag, without any ROS graph.

    python scripts/estimate_from_bag.py BAG [--params-file FILE ...] [-p NAME:=VALUE ...]
                                        [--json OUT]

Runs the load_estimator node's own code (dualarm_control.estimation.estimate_stream's
EstimationStream, fed through the node's message conversions) over the bag's
/leader/joint_states, /follower/joint_states, /leader/wrench and /follower/wrench, in the
order of their stamps (each stamp's four in the stream's order): the order the recorder
received them across topics is its own, not the live estimator's, and a stamp completed
after a newer one is skipped by the stream. Parameters as the node takes them: the
load_estimator section of each --params-file (e.g. the run's scenario), then -p overrides;
without --params-file, those the bag says the live node ran with (its dualarm_run metadata:
run_cell.py's bags), which it says it uses. Prints the estimate with its standard
deviations; with --json writes mass_kg, com_m, com_frame, inertia_kgm2 (about the centre of
mass), std, condition_number, samples, status. When the bag also holds the live node's
/load_estimate, the estimate at the stamp of its last one is compared with it.
"""

import argparse
import json
from pathlib import Path
import sys

import yaml

from dualarm_control.config import ConfigError, resolve
from dualarm_control.estimation.estimator_settings import estimator_parameters
from dualarm_control.estimation.online_estimator import estimator_from_parameters
from dualarm_sim.bringup.bag import bag_file, read_run
from dualarm_sim.bringup.offline.estimator_replay import live_comparison, replay, summary
from dualarm_sim.scenario_check import (
    assignment_value,
    check_values,
    node_parameters,
    scenario_sections,
)


def _values(files: list[Path], overrides: list[str], bag: Path) -> dict:
    given = {}
    if not files:
        run = read_run(bag)
        if run is not None and 'load_estimator' in run.get('parameters', {}):
            names = {spec.name for spec in estimator_parameters()}     # not the watchdog's
            given = {k: v for k, v in run['parameters']['load_estimator'].items() if k in names}
            print(f"estimate_from_bag: the live node's parameters, from the bag (scenario "
                  f"{run.get('scenario')})", file=sys.stderr)
        else:
            print('estimate_from_bag: the bag does not say its parameters and no '
                  '--params-file: the node defaults', file=sys.stderr)
    for path in files:                 # every section and key checked, as run_cell does
        given.update(scenario_sections(path).get('load_estimator', {}))
    for override in overrides:
        name, separator, text = override.partition(':=')
        if not separator:
            raise ConfigError(f'-p needs NAME:=VALUE, got {override!r}')
        value = {name: assignment_value(text)}
        problems = check_values('load_estimator', value, node_parameters()['load_estimator'],
                                '-p ')
        if problems:
            raise ConfigError('\n'.join(problems))
        given.update(value)
    return resolve(estimator_parameters(), given)


def main() -> int:
    """Parse the options, estimate, print, write."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('bag', type=Path, help='the bag: its folder or its .mcap file')
    parser.add_argument('--params-file', type=Path, action='append', default=[],
                        help='a ROS 2 parameters YAML with a load_estimator section')
    parser.add_argument('-p', dest='overrides', action='append', default=[],
                        metavar='NAME:=VALUE', help='one parameter, as ros2 run takes it')
    parser.add_argument('--json', type=Path, help='write the estimate here')
    args = parser.parse_args()
    try:
        args.bag = bag_file(args.bag)              # a bag folder's .mcap, or the file
    except FileNotFoundError as error:
        print(f'estimate_from_bag: {error}', file=sys.stderr)
        return 1
    try:
        values = _values(args.params_file, args.overrides, args.bag)
    except (ConfigError, OSError, yaml.YAMLError) as error:
        print(f'estimate_from_bag: {error}', file=sys.stderr)
        return 2
    estimates, live, rejected = replay(args.bag, values)
    frame = estimator_from_parameters(values).follower.sensor_frame
    result = summary(estimates[-1], frame)
    result['rejected_messages'] = rejected
    if live:
        result['live'] = live_comparison(estimates, live[-1])
    std = result['std']
    print(f"status      {result['status']} ({result['status_message']})")
    print(f"samples     {result['samples']}   condition number {result['condition_number']:.4g}")
    print(f"mass        {result['mass_kg']:.6g} kg  +- {std['mass_kg']:.2g}")
    if std['com_m'] is not None:
        com = ', '.join(f'{c:.5f}' for c in result['com_m'])
        spread = ', '.join(f'{s:.1e}' for s in std['com_m'])
        print(f'com         [{com}] m in {frame}  +- [{spread}]')
    for row in result['inertia_kgm2']:
        print('inertia     ' + '  '.join(f'{v:10.6f}' for v in row) + '  kg m^2 (about CoM)')
    if 'live' in result:
        difference = result['live'].get('max_parameter_difference')
        print(f"live        m = {result['live']['mass_kg']:.6g} kg at "
              f"{result['live']['stamp_ns'] * 1e-9:.3f} s; offline differs by "
              f"{difference if difference is not None else 'n/a (no estimate at that stamp)'}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
