"""The cell's control loop in one Python loop, without ROS: for benchmarks and tests.

The same core objects the nodes wrap, exchanged in the lockstep order of the graph: state
k in, both commands for k out, one plant step. :func:`run_closed_loop`: plant, leader and
follower (zero desired wrench, no supervisor). :func:`run_scenario`: every node of a
scenario file, the supervisor's strategies and the estimator included.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dualarm_control.arm_model import load_arm
from dualarm_control.config import (
    arm_from_parameters,
    load_parameters_file,
    resolve,
    role_arm_values,
)
from dualarm_control.force_control import FOLLOWER_PARAMETERS, FollowerController, FollowerGains
from dualarm_control.load_distribution import KnownLoad, in_frame
from dualarm_control.load_estimator import (
    CONVERGED,
    EstimationStream,
    estimator_from_parameters,
    estimator_parameters,
)
from dualarm_control.position_control import LEADER_PARAMETERS, LeaderController, LeaderGains
from dualarm_control.supervisor import (
    Supervisor,
    TrackingInput,
    supervisor_parameters,
    supervisor_settings,
)
from dualarm_control.trajectory import trajectory_from_parameters
from dualarm_sim.config import simulator_settings
from dualarm_sim.plant import DualArmPlant, PlantConfig, PlantState


def run_closed_loop(config: PlantConfig, trajectory, duration: float,
                    on_state: Callable[[PlantState], None] | None = None,
                    leader_gains: LeaderGains | None = None) -> dict[str, float]:
    """Run the loop for ``duration`` [s] of sim time from the default reset.

    :param trajectory: the leader's (``sample(t) -> JointSample``).
    :param on_state: called with every state, the first (t = 0) included.
    :return: the leader's largest required torque over its limit [1] and the steps run.
    """
    plant = DualArmPlant(config)
    plant.reset(trajectory.sample(0.0).q)
    leader = load_arm(config.leader_arm, 'leader_', base_placement=config.leader_base,
                      gravity=config.gravity)
    if config.leader_torque_limits is not None:
        leader.model.effortLimit = np.asarray(config.leader_torque_limits, dtype=float)
    follower = load_arm(config.follower_arm, 'follower_', base_placement=config.follower_base,
                        gravity=config.gravity)
    leader_law = LeaderController(leader, leader_gains or LeaderGains())
    follower_law = FollowerController(follower, config.dt)
    zero = np.zeros(6)
    state = plant.state
    steps = int(round(duration / config.dt))
    worst = 0.0
    for k in range(steps):
        if on_state is not None:
            on_state(state)
        arm_l, arm_f = state.arms['leader'], state.arms['follower']
        command = leader_law.update(arm_l.q, arm_l.qd, trajectory.sample(k * config.dt))
        worst = max(worst, float(np.max(np.abs(command.torque_required)
                                        / leader.torque_limits)))
        torque = follower_law.update(arm_f.q, arm_f.qd, arm_f.wrench, zero, zero).torque
        state = plant.step(command.torque, torque)
    if on_state is not None:
        on_state(state)
    return {'leader_torque_over_limit_max': worst, 'steps': steps}


# --- the whole graph in one loop: every node's core object, built from a scenario -------

NODES = ('plant_simulator', 'leader_position_controller', 'follower_force_controller',
         'compensation_supervisor', 'load_estimator')


@dataclass(frozen=True)
class StepRecord:
    """What :func:`run_scenario` reports of one step (state k and what answered it)."""

    time: float                      # t_k [s]
    leader_ratio: float              # max_j |T1_j required| / limit_j [1]
    follower_ratio: float            # the same for the follower [1]
    position_error: float            # eps of Eq. 24 [m]
    load_known: bool                 # Strategy 1 uses a known load
    handover: float                  # its share in what is sent [0, 1]
    compensation_active: bool
    estimate: object | None          # the estimate published at this step, if any


def scenario_values(path: str | Path) -> dict[str, dict[str, Any]]:
    """Return every node's ros__parameters of a scenario file (empty where absent)."""
    return {node: load_parameters_file(path, node) for node in NODES}


def run_scenario(values: Mapping[str, Mapping[str, Any]], duration: float | None = None,
                 strategy: str | None = None,
                 on_step: Callable[[StepRecord], None] | None = None) -> dict[str, Any]:
    """Run a scenario's graph in one Python loop, in the graph's lockstep order.

    Each node's core object is built from its section exactly as the node builds it
    (parameter specs, checks and defaults included). Per step k: the leader answers state k
    with the supervisor's feed-forward of step k-1, the follower with its wrench of step k-1
    (the graph's ``wait_for_*``), the supervisor computes step k, the estimator takes sample
    k and publishes when due (the supervisor uses a converged estimate after its latency),
    and the plant steps. No rclpy: for tests and benchmarks of the laws, not of the graph.

    :return: summary figures (see the keys) of the run.
    """
    plant_settings = simulator_settings(values.get('plant_simulator', {}))
    config = plant_settings.plant
    leader_values = resolve(LEADER_PARAMETERS, values.get('leader_position_controller', {}))
    follower_values = resolve(FOLLOWER_PARAMETERS, values.get('follower_force_controller', {}))
    supervisor_values = dict(values.get('compensation_supervisor', {}))
    if strategy is not None:
        supervisor_values['strategy'] = strategy
    supervisor_values = resolve(supervisor_parameters(), supervisor_values)
    estimator_values = resolve(estimator_parameters(), values.get('load_estimator', {}))
    leader = arm_from_parameters(leader_values, 'leader_')
    follower = arm_from_parameters(follower_values, 'follower_')
    defaults = {'gravity': supervisor_values['leader_gravity'], 'torque_limits': []}
    supervisor = Supervisor(
        arm_from_parameters(role_arm_values(supervisor_values, 'leader', defaults), 'leader_'),
        arm_from_parameters(role_arm_values(supervisor_values, 'follower', defaults),
                            'follower_'),
        supervisor_settings(supervisor_values))
    estimator = estimator_from_parameters(estimator_values)
    stream = EstimationStream(estimator, int(round(estimator_values['publish_period'] * 1e9)))
    trajectory = trajectory_from_parameters(leader_values)
    start = float(leader_values['trajectory_start'])
    leader_law = LeaderController(leader, LeaderGains(leader_values['omega'],
                                                      leader_values['zeta']))
    follower_law = FollowerController(follower, config.dt,
                                      FollowerGains(follower_values['force_kp'],
                                                    follower_values['force_ki']))
    plant = DualArmPlant(config)
    plant.reset(np.asarray(plant_settings.leader_initial_q, dtype=float))
    duration = plant_settings.duration if duration is None else duration
    steps = int(round(duration / config.dt))
    zero = np.zeros(6)
    previous = None                            # the supervisor's output of step k-1
    summary = {'leader_torque_over_limit_max': 0.0, 'follower_torque_over_limit_max': 0.0,
               'leader_position_error_max_m': 0.0, 'load_known_at_s': None,
               'leader_torque_over_limit_max_load_known': 0.0,
               'leader_position_error_max_m_load_known': 0.0, 'steps': steps,
               'final_estimate': None}
    state = plant.state
    for k in range(steps):
        stamp = k * int(round(config.dt * 1e9))
        t = stamp * 1e-9
        arm_l, arm_f = state.arms['leader'], state.arms['follower']
        desired = trajectory.sample(t - start)
        feedforward = (None if previous is None else in_frame(
            previous.leader_wrench, leader.placement(arm_l.q, leader.sensor_frame)))
        command = leader_law.update(arm_l.q, arm_l.qd, desired, feedforward)
        compensation = (zero if previous is None else in_frame(
            previous.follower_wrench, follower.placement(arm_f.q, follower.sensor_frame)))
        follower_out = follower_law.update(arm_f.q, arm_f.qd, arm_f.wrench, zero, compensation)
        previous = supervisor.step(
            stamp, arm_l.q, arm_l.qd, desired.q, desired.qd,
            TrackingInput(command.position_error, command.torque_required,
                          leader.torque_limits, command.at_limit),
            arm_f.q, arm_f.qd, arm_f.wrench)
        estimate = None
        for name, value in (('leader_state', (arm_l.q, arm_l.qd)),
                            ('follower_state', (arm_f.q, arm_f.qd)),
                            ('leader_wrench', arm_l.wrench), ('follower_wrench', arm_f.wrench)):
            estimate = stream.offer(stamp, name, value) or estimate
        if estimate is not None:
            summary['final_estimate'] = estimate
            if estimate.status == CONVERGED and estimate.consistent:
                supervisor.offer_load(estimate.stamp_ns, KnownLoad(estimate.mass, estimate.com,
                                                                estimate.inertia))
        step = previous.strategy1
        record = StepRecord(
            t, float(np.max(np.abs(command.torque_required) / leader.torque_limits)),
            float(np.max(np.abs(follower_out.torque_required) / follower.torque_limits)),
            command.error_norm, bool(step is not None and step.share is not None),
            step.handover if step is not None else 0.0,
            bool(previous.compensation is not None and previous.compensation.active), estimate)
        _summarise(summary, record)
        if on_step is not None:
            on_step(record)
        state = plant.step(command.torque, follower_out.torque)
    return summary


def _summarise(summary: dict[str, Any], record: StepRecord) -> None:
    summary['leader_torque_over_limit_max'] = max(summary['leader_torque_over_limit_max'],
                                                  record.leader_ratio)
    summary['follower_torque_over_limit_max'] = max(
        summary['follower_torque_over_limit_max'], record.follower_ratio)
    summary['leader_position_error_max_m'] = max(summary['leader_position_error_max_m'],
                                                 record.position_error)
    if record.load_known:
        if summary['load_known_at_s'] is None:
            summary['load_known_at_s'] = record.time
        summary['leader_torque_over_limit_max_load_known'] = max(
            summary['leader_torque_over_limit_max_load_known'], record.leader_ratio)
        summary['leader_position_error_max_m_load_known'] = max(
            summary['leader_position_error_max_m_load_known'], record.position_error)
