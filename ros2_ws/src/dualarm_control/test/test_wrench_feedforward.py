"""The baseline strategy wrench_feedforward (supervisor.py): signs, the split, the filter,
and what it does on the scenarios, in the twin."""

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.distribution.spatial import on_load
from dualarm_control.position_control import DELTA_PAPER
from dualarm_control.supervisor import (
    LowPass,
    Supervisor,
    SupervisorInputs,
    SupervisorSettings,
    TrackingInput,
)
from dualarm_sim.closed_loop import run_scenario, scenario_values

SCENARIOS = Path(__file__).resolve().parents[1] / 'scenarios'


def test_a_reading_turns_into_the_opposite_wrench_on_the_load_about_the_world_origin():
    rng = np.random.default_rng(3)
    worldMsensor = pin.SE3.Random()
    reading = rng.normal(size=6)                 # what the load exerts on the arm, sensor
    wrench = on_load(worldMsensor, reading)
    force = worldMsensor.rotation @ -reading[:3]
    torque = worldMsensor.rotation @ -reading[3:] + np.cross(worldMsensor.translation, force)
    assert_allclose(wrench, np.concatenate([force, torque]), atol=1e-12)


def test_the_two_readings_of_a_held_load_are_its_weight_and_the_follower_gets_its_share(
        held_cell):
    """The default cell held at rest: the arms' wrenches on the bar sum to -m g (up), with
    the moment of the weight about the origin; the follower is asked for its share."""
    plant, leader, follower = held_cell
    config = plant.config
    hold = plant.holding_torques()               # the chain at rest, the bar's weight shared
    for _ in range(50):                          # the sensors' filters settle
        state = plant.step(hold['leader'], hold['follower'])
    settings = SupervisorSettings(strategy='wrench_feedforward', feedforward_share=0.3,
                                  feedforward_filter=0.0)
    supervisor = Supervisor(leader, follower, settings)
    l_arm, f_arm = state.arms['leader'], state.arms['follower']
    tracking = TrackingInput(np.zeros(3), np.zeros(6), leader.torque_limits, np.zeros(6, bool))
    output = supervisor.step(SupervisorInputs(0, l_arm.q, l_arm.qd, l_arm.q, l_arm.qd, tracking,
                                              f_arm.q, f_arm.qd, f_arm.wrench, l_arm.wrench))
    total = output.follower_wrench + output.leader_wrench
    mass = config.load.mass
    com = plant.load_placement().translation
    weight = -mass * np.asarray(config.gravity, dtype=float)        # what the arms hold up
    assert weight[2] > 9.0 * mass
    assert_allclose(total[:3], weight, atol=1e-3 * mass)
    assert_allclose(total[3:], np.cross(com, weight), atol=1e-3 * mass)
    assert_allclose(output.follower_wrench, 0.3 * total, atol=1e-12)


def test_the_low_pass_starts_at_its_first_input_and_follows_a_step_at_its_time_constant():
    low = LowPass(0.05)
    assert_allclose(low.update(np.ones(2), 1e-3), 1.0)
    for _ in range(50):                          # 50 ms after a step to 0: e^-1 left
        value = low.update(np.zeros(2), 1e-3)
    assert value[0] == pytest.approx((0.05 / 0.051) ** 50)
    assert_allclose(LowPass(0.0).update(np.full(2, 7.0), 1e-3), 7.0)
    with pytest.raises(ValueError, match='>= 0'):
        LowPass(-1.0)


def test_the_baseline_carries_the_lifted_bar_with_half_the_torque_but_not_the_paper_panel():
    """What the baseline is worth, as measured: with gravity the measured weight fed
    forward halves the leader's torque (0.52 of its limits where Strategy 2 needs 0.91 and
    the leader alone stops the cell), eps within 6 delta; on the paper's panel (no gravity,
    the load's inertia large against the wrist's) the fed-back inertial reaction puts the
    leader at its limit (from 3.4 s, as the path speeds up), where Strategy 2 keeps it at
    0.94."""
    lift = run_scenario(scenario_values(SCENARIOS / 'lift_and_carry.yaml'),
                        strategy='wrench_feedforward')
    assert lift['leader_torque_over_limit_max'] < 0.6
    assert lift['steps_at_limit'] == {'leader': 0, 'follower': 0}
    assert lift['leader_position_error_max_m'] < 6 * DELTA_PAPER
    assert lift['protective_stop'] is None
    paper = run_scenario(scenario_values(SCENARIOS / 'paper_section4.yaml'),
                         strategy='wrench_feedforward')
    assert paper['leader_torque_over_limit_max'] > 1.0
    assert paper['verdict']['verdict'] == 'degraded'
