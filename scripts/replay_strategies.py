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

from dualarm_control.bag import bag_file, read_messages, read_run, run_namespace
from dualarm_control.config import (
    ConfigError,
    arm_from_parameters,
    resolve,
    role_arm_values,
)
from dualarm_control.distribution.load_sharing import KnownLoad
from dualarm_control.exchange import StampJoin
from dualarm_control.load_estimator import CONVERGED
from dualarm_control.scenario_check import scenario_sections
from dualarm_control.supervisor import (
    STRATEGIES,
    Supervisor,
    TrackingInput,
    supervisor_parameters,
    supervisor_settings,
)

INPUTS = {'/leader/joint_states': 'leader_state', '/leader/joint_reference': 'leader_reference',
          '/leader/tracking': 'tracking', '/follower/joint_states': 'follower_state',
          '/follower/wrench': 'follower_wrench', '/leader/wrench': 'leader_wrench'}
SENT = {'/follower/compensation_wrench': 'follower', '/leader/feedforward_wrench': 'leader'}


def _supervisors(values: dict, strategies: list[str]):
    defaults = {'gravity': values['leader_gravity'], 'torque_limits': []}
    leader = arm_from_parameters(role_arm_values(values, 'leader', defaults), 'leader_')
    follower = arm_from_parameters(role_arm_values(values, 'follower', defaults), 'follower_')
    return leader, follower, {s: Supervisor(leader, follower, supervisor_settings(
        {**values, 'strategy': s})) for s in strategies}


def replay(bag: Path, values: dict, strategies: list[str]) -> dict:
    """Return, per strategy, each step's (stamp, follower wrench, leader wrench), and the bag's."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState

    from dualarm_control.nodes import conversions
    from dualarm_control.nodes.cdr import deserialize
    from dualarm_msgs.msg import LeaderTracking, LoadEstimate

    leader, follower, supervisors = _supervisors(values, strategies)
    types = {'leader_state': JointState, 'leader_reference': JointState,
             'tracking': LeaderTracking, 'follower_state': JointState,
             'follower_wrench': WrenchStamped, 'leader_wrench': WrenchStamped}
    join = StampJoin(INPUTS.values())
    steps = {s: [] for s in strategies}
    recorded = {'follower': {}, 'leader': {}}
    for topic, _type, data, _log, _publish in read_messages(bag, run_namespace(bag)):
        if topic in SENT:
            msg = deserialize(data, WrenchStamped)
            recorded[SENT[topic]][conversions.stamp_to_nanoseconds(msg.header.stamp)] = (
                conversions.wrench_to_array(msg.wrench))
            continue
        if topic == '/load_estimate':
            msg = deserialize(data, LoadEstimate)
            if msg.status == CONVERGED and msg.physically_consistent:
                c = msg.center_of_mass
                load = KnownLoad(msg.mass, np.array([c.x, c.y, c.z]),
                                 np.asarray(msg.inertia, dtype=float).reshape(3, 3))
                for supervisor in supervisors.values():
                    supervisor.offer_load(conversions.stamp_to_nanoseconds(msg.header.stamp),
                                          load)
            continue
        name = INPUTS.get(topic)
        if name is None:
            continue
        msg = deserialize(data, types[name])
        if name == 'tracking':
            value = TrackingInput(*conversions.tracking_values(msg, leader.joint_names))
        elif name.endswith('wrench'):
            value = conversions.wrench_to_array(msg.wrench)
        else:
            names = (follower if name == 'follower_state' else leader).joint_names
            value = (conversions.joint_values(msg, 'position', names),
                     conversions.joint_values(msg, 'velocity', names))
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        inputs = join.offer(stamp, name, value)
        if inputs is None:
            continue
        (q1, qd1), (q1_ref, qd1_ref) = inputs['leader_state'], inputs['leader_reference']
        q2, qd2 = inputs['follower_state']
        for strategy, supervisor in supervisors.items():
            out = supervisor.step(stamp, q1, qd1, q1_ref, qd1_ref, inputs['tracking'], q2,
                                  qd2, inputs['follower_wrench'], inputs['leader_wrench'])
            steps[strategy].append((stamp, out.follower_wrench, out.leader_wrench))
    return {'steps': steps, 'recorded': recorded}


def agreement(steps: list, recorded: dict) -> dict:
    """Return how a strategy's replayed wrenches compare with the bag's, stamp by stamp."""
    diffs = [max(float(np.max(np.abs(f - recorded['follower'][t]))),
                 float(np.max(np.abs(ff - recorded['leader'][t]))))
             for t, f, ff in steps if t in recorded['follower'] and t in recorded['leader']]
    return {'steps_compared': len(diffs), 'max_difference': max(diffs) if diffs else None}


def figures(steps: list) -> dict:
    """Return a strategy's largest asked forces and moments [N, N m] (world, about origin)."""
    if not steps:
        return {'steps': 0}
    follower = np.array([f for _, f, _ in steps])
    leader = np.array([ff for _, _, ff in steps])
    return {'steps': len(steps),
            'follower_force_max_n': float(np.max(np.linalg.norm(follower[:, :3], axis=1))),
            'follower_moment_max_nm': float(np.max(np.linalg.norm(follower[:, 3:], axis=1))),
            'leader_force_max_n': float(np.max(np.linalg.norm(leader[:, :3], axis=1))),
            'leader_moment_max_nm': float(np.max(np.linalg.norm(leader[:, 3:], axis=1)))}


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
