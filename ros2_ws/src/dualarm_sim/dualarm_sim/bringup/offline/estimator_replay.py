"""Estimate the load from a recorded bag with the load_estimator node's own code.

The node's EstimationStream, fed through the node's message conversions, runs over the
bag's /leader/joint_states, /follower/joint_states, /leader/wrench and /follower/wrench in
the order of their stamps (each stamp's four in the stream's order): the order the
recorder received them across topics is its own, not the live estimator's, and a stamp
completed after a newer one is skipped by the stream. The live node's /load_estimate in
the bag is compared with the offline estimate at its stamp (:func:`live_comparison`).
"""

from pathlib import Path

import numpy as np

from dualarm_control.estimation.estimate_status import STATUS_NAMES
from dualarm_control.estimation.estimate_stream import EstimationStream
from dualarm_control.exchange import stamp_nanoseconds
from dualarm_sim.bringup.bag import read_messages, run_namespace

TOPICS = {'/leader/joint_states': 'leader_state', '/follower/joint_states': 'follower_state',
          '/leader/wrench': 'leader_wrench', '/follower/wrench': 'follower_wrench'}


def replay(bag: Path, values: dict):
    """Return every estimate the node would have published, and the bag's live ones."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState

    from dualarm_control.nodes import conversions
    from dualarm_control.nodes.load_estimator import estimator_input
    from dualarm_control.transport.cdr import deserialize
    from dualarm_msgs.msg import LoadEstimate

    stream = EstimationStream.from_parameters(values)
    estimator = stream.estimator
    types = {'leader_state': JointState, 'follower_state': JointState,
             'leader_wrench': WrenchStamped, 'follower_wrench': WrenchStamped}
    estimates, live, rejected, inputs = [], [], 0, []
    order = {name: i for i, name in enumerate(EstimationStream.INPUTS)}
    messages = read_messages(bag, run_namespace(bag))
    for index, (topic, _type, data, _log, _publish) in enumerate(messages):
        if topic == '/load_estimate':
            live.append(deserialize(data, LoadEstimate))
            continue
        name = TOPICS.get(topic)
        if name is None:
            continue
        msg = deserialize(data, types[name])
        try:
            value = estimator_input(estimator, name, msg)
        except conversions.MessageError:
            rejected += 1
            continue
        inputs.append((conversions.stamp_to_nanoseconds(msg.header.stamp), order[name], index,
                       name, value))
    for stamp, _, _, name, value in sorted(inputs, key=lambda item: item[:3]):
        estimate = stream.offer(stamp, name, value)
        if estimate is not None:
            estimates.append(estimate)
    estimates += stream.close()              # the live node's once its inputs stop
    return estimates, live, rejected


def summary(estimate, frame: str) -> dict:
    """Return the JSON of one estimate."""
    std = estimate.std
    mass = estimate.mass
    return {
        'mass_kg': mass,
        'com_m': np.asarray(estimate.com).tolist(),
        'com_frame': frame,
        'inertia_kgm2': np.asarray(estimate.inertia).tolist(),
        'std': {'mass_kg': float(std[0]),
                'com_m': (std[1:4] / mass).tolist() if mass > 0 else None,
                'parameters': std.tolist()},
        'parameters': estimate.parameters.tolist(),
        'wrench_offset': np.asarray(estimate.bias).tolist(),
        'condition_number': estimate.condition_number,
        'samples': estimate.samples,
        'status': STATUS_NAMES[estimate.status],
        'status_message': estimate.message,
        'stamp_ns': estimate.stamp_ns,
    }


def live_comparison(estimates: list, last) -> dict:
    """Return the live node's ``last`` /load_estimate beside the offline one at its stamp."""
    stamp = stamp_nanoseconds(last.header.stamp.sec, last.header.stamp.nanosec)
    same = [e for e in estimates if e.stamp_ns == stamp and e.samples == last.sample_count]
    live = {'stamp_ns': stamp, 'mass_kg': last.mass, 'samples': last.sample_count,
            'offline_at_same_stamp': bool(same)}
    if same:
        live['max_parameter_difference'] = float(np.max(np.abs(
            same[-1].parameters - np.asarray(last.parameters))))
    return live
