"""The load's weight from the two wrists (measured_gravity.py) and what it buys Strategy 2."""

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.measured_gravity import MeasuredGravity, static_regressor
from dualarm_control.position_control import DELTA_PAPER
from dualarm_sim.closed_loop import run_scenario, scenario_values
from dualarm_sim.plant import DualArmPlant

SCENARIOS = Path(__file__).resolve().parents[1] / 'scenarios'
GRAVITY = np.array([0.0, 0.0, -9.81])


def held_wrench(mass, com_in_sensor, worldMsensor):
    """What two arms exert on a load held still: its weight up, about the world origin."""
    force = -mass * GRAVITY
    com = worldMsensor.act(np.asarray(com_in_sensor, dtype=float))
    return np.concatenate([force, np.cross(com, force)])


def test_the_static_regressor_gives_a_held_load_s_wrench():
    rng = np.random.default_rng(5)
    for _ in range(5):
        placement = pin.SE3.Random()
        mass, com = rng.uniform(1, 10), rng.normal(size=3)
        theta = np.concatenate([[mass], mass * com])
        assert_allclose(static_regressor(GRAVITY, placement) @ theta,
                        held_wrench(mass, com, placement), atol=1e-9)


def test_the_weight_is_found_within_a_few_time_constants_and_follows_the_pose():
    fit = MeasuredGravity(GRAVITY, 0.02)
    mass, com = 8.0, np.array([0.1, -0.25, 0.05])
    for k in range(300):                 # 0.3 s of a turning wrist, 15 time constants
        placement = pin.SE3(pin.exp3(np.array([0.3, 0.2, 0.1]) * k * 1e-3),
                            np.array([0.5, 0.1, 0.4]))
        static = fit.update(held_wrench(mass, com, placement), placement, 1e-3)
    assert_allclose(static, held_wrench(mass, com, placement), rtol=1e-6, atol=1e-6)
    # half a time constant after the load doubled: most of the new weight is in
    for _ in range(10):
        static = fit.update(held_wrench(2 * mass, com, placement), placement, 1e-3)
    assert 1.3 * mass * 9.81 < static[2] < 2 * mass * 9.81


def test_the_weight_enters_from_zero_over_its_time_constant_however_time_is_cut():
    placement = pin.SE3(pin.exp3(np.array([0.3, 0.2, 0.1])), np.array([0.5, 0.1, 0.4]))
    wrench = held_wrench(4.0, [0.0, 0.0, 0.25], placement)
    for periods in ([1e-3] * 10, [0.5e-3, 2.5e-3, 1e-3, 3e-3, 0.5e-3, 2.5e-3]):
        fit = MeasuredGravity(GRAVITY, 0.05)
        for period in periods:
            static = fit.update(wrench, placement, period)
        # 10 ms in, 1 - exp(-0.2) of it: no step at the start, whatever the jitter
        assert_allclose(static, (1.0 - np.exp(-0.2)) * wrench, rtol=1e-6, atol=1e-6)


def test_a_held_load_s_start_does_not_jolt_the_leader(monkeypatch):
    # estimation: the bar is held from t = 0; fed at once, the first samples' fit (its
    # acceleration term the start's jerk) jolted joint 5 by 31 rad/s^2 at 2 ms
    # (the plant's every control period: one physics step each in this scenario, at 1 ms)
    accelerations = []
    advance = DualArmPlant.advance

    def watched_advance(plant, leader, follower, substeps=1):
        assert substeps == 1
        state = advance(plant, leader, follower, substeps)
        accelerations.append(np.max(np.abs(state.arms['leader'].qdd)))
        return state
    monkeypatch.setattr(DualArmPlant, 'advance', watched_advance)

    def peak(measured_gravity):
        values = scenario_values(SCENARIOS / 'estimation.yaml')
        values['plant_simulator']['duration'] = 0.03
        values['compensation_supervisor']['measured_gravity'] = measured_gravity
        accelerations.clear()
        run_scenario(values)
        return max(accelerations)
    assert peak(True) < 1.1 * peak(False)


def test_without_gravity_nothing_is_fed_forward():
    fit = MeasuredGravity(np.zeros(3), 0.02)
    assert not fit.active
    assert_allclose(fit.update(np.ones(6), pin.SE3.Identity(), 1e-3), 0.0)
    with pytest.raises(ValueError, match='> 0 s'):
        MeasuredGravity(GRAVITY, 0.0)


def _lift(measured_gravity: bool):
    values = scenario_values(SCENARIOS / 'lift_and_carry.yaml')
    values['compensation_supervisor'] = dict(values['compensation_supervisor'],
                                             measured_gravity=measured_gravity)
    return values


def test_without_the_measured_weight_strategy_2_holds_the_lifted_bar_at_14_delta():
    """What the measured weight buys (on by default; with it the lift stays within 3 delta:
    dualarm_sim/test/test_lift_off.py): off, the follower meets its capacity at about 0.4 s
    carrying all the leader's model lacks, and eps stays at 13-14 delta for 2 s."""
    summary = run_scenario(_lift(False), strategy='force_compensation')
    assert summary['leader_position_error_max_m'] > 10 * DELTA_PAPER
    assert summary['follower_torque_over_limit_max'] > 0.89


def test_with_the_sensor_s_acceleration_an_accelerating_load_gives_its_weight_alone():
    """F0 = m (a - g) and its moment: given a, the fit finds the weight, not the push."""
    mass, com = 8.0, np.array([0.1, -0.25, 0.05])
    plain, measured = MeasuredGravity(GRAVITY, 0.02), MeasuredGravity(GRAVITY, 0.02)
    for k in range(300):                 # 15 time constants: all of the weight is in
        placement = pin.SE3(pin.exp3(np.array([0.3, 0.2, 0.1]) * k * 1e-3),
                            np.array([0.5, 0.1, 0.4]))
        a = np.array([1.5 * np.sin(20e-3 * k), 0.0, 2.0])     # the arms push it up, 2 m/s^2
        force = mass * (a - GRAVITY)
        pushed = np.concatenate([force, np.cross(placement.act(com), force)])
        biased = plain.update(pushed, placement, 1e-3)
        weight = measured.update(pushed, placement, 1e-3, acceleration=a)
    assert_allclose(weight, held_wrench(mass, com, placement), rtol=1e-6, atol=1e-6)
    assert biased[2] > 1.15 * mass * 9.81           # without a: the push taken for weight


def test_with_the_acceleration_the_lift_holds_three_times_the_graph_s_latencies():
    """Under the 250 Hz graph's timing model with every latency tripled (the realtime
    margin's test), the measured weight without the acceleration diverged at 3x (a 12.5 Hz
    oscillation from 4 s, protective stop); with it (the default), the lifted bar stays
    within 3 delta."""
    from dualarm_sim.timing import fitted_model

    model = fitted_model()
    values = _lift(True)
    summary = run_scenario(values, strategy='force_compensation',
                           control_period=model.control_period, timing=model.scaled(3.0),
                           seed=0)
    assert summary['protective_stop'] is None
    assert summary['leader_position_error_max_m'] <= 3 * DELTA_PAPER
    assert summary['leader_torque_over_limit_max'] <= 1.0
    values['compensation_supervisor']['measured_gravity_acceleration'] = False
    without = run_scenario(values, strategy='force_compensation',
                           control_period=model.control_period, timing=model.scaled(3.0),
                           seed=0)
    assert without['protective_stop'] is not None
