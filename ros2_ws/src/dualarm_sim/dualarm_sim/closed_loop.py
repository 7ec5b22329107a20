"""The cell's control loop in one Python loop, without ROS: for benchmarks and tests.

The same core objects the nodes wrap (plant, leader position controller, follower force
controller with zero desired wrench), exchanged in the lockstep order of the graph: state
k in, both commands for k out, one plant step. No compensation: what the leader cannot
carry saturates it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dualarm_control.arm_model import load_arm
from dualarm_control.force_control import FollowerController
from dualarm_control.position_control import LeaderController, LeaderGains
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
