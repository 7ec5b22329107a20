"""Replay one recorded run's supervisor inputs through every strategy, offline.

The supervisor's inputs are read from an MCAP bag of a lockstep run (both arms' joint
states and wrist readings, the leader's reference and tracking, /load_estimate) in the
order they were recorded, joined by stamp as the node does (exchange.StampJoin), and a
fresh Supervisor per strategy is stepped on them. Open loop: every strategy answers the
same recorded states. The recorded strategy's answers are compared with the bag's
/follower/compensation_wrench and /leader/feedforward_wrench (:func:`agreement`).
"""

from pathlib import Path

import numpy as np

from dualarm_control.distribution.load_sharing import KnownLoad
from dualarm_control.estimation.estimate_status import CONVERGED
from dualarm_control.exchange import StampJoin
from dualarm_control.supervisor import (
    Supervisor,
    SupervisorInputs,
    TrackingInput,
    supervisor_arms,
    supervisor_settings,
)
from dualarm_sim.bringup.bag import read_messages, run_namespace

INPUTS = {'/leader/joint_states': 'leader_state', '/leader/joint_reference': 'leader_reference',
          '/leader/tracking': 'tracking', '/follower/joint_states': 'follower_state',
          '/follower/wrench': 'follower_wrench', '/leader/wrench': 'leader_wrench'}
SENT = {'/follower/compensation_wrench': 'follower', '/leader/feedforward_wrench': 'leader'}


def _supervisors(values: dict, strategies: list[str]):
    leader, follower = supervisor_arms(values)
    return leader, follower, {s: Supervisor(leader, follower, supervisor_settings(
        {**values, 'strategy': s})) for s in strategies}


def replay(bag: Path, values: dict, strategies: list[str]) -> dict:
    """Return, per strategy, each step's (stamp, follower wrench, leader wrench), and the bag's."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState

    from dualarm_control.nodes import conversions
    from dualarm_control.transport.cdr import deserialize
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
        step = SupervisorInputs.from_step(stamp, inputs)
        for strategy, supervisor in supervisors.items():
            out = supervisor.step(step)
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
