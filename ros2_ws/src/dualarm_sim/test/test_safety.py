"""The protective stop (dualarm_sim/safety.py) and a run's verdict (dualarm_control/verdict.py)."""

from dataclasses import replace
import math

import numpy as np
import pytest

from dualarm_control.verdict import EXIT_CODES, run_verdict
from dualarm_sim.plant import DualArmPlant, PlantConfig
from dualarm_sim.safety import SafetyLimits, SafetyMonitor


@pytest.fixture(scope='module')
def plant():
    plant = DualArmPlant(PlantConfig())
    plant.reset()
    return plant


def monitor(plant, **limits):
    arms = plant.arms
    return SafetyMonitor(SafetyLimits(**limits), arms)


def holding(plant):
    return {role: torque.copy() for role, torque in plant.holding_torques().items()}


def test_a_cell_at_rest_on_its_reference_is_not_stopped(plant):
    watch = monitor(plant)
    q = plant.state.arms['leader'].q
    for k in range(1000):
        assert watch.check(k * 1e-3, k, plant.state, holding(plant), q) is None
    assert not watch.tripped and watch.position_error_max == 0.0


def test_the_leaders_following_error_stops_the_arms(plant):
    watch = monitor(plant, position_error=0.01)
    q = plant.state.arms['leader'].q
    off = q.copy()
    off[1] += 0.002                       # about 1.5 mm at the end effector
    assert watch.check(0.0, 0, plant.state, holding(plant), off) is None
    off[1] += 0.05
    stop = watch.check(0.5, 500, plant.state, holding(plant), off)
    assert stop is not None and 'following error' in stop.reason
    assert stop.as_dict() == {'reason': stop.reason, 'time_s': 0.5, 'step': 500}
    assert watch.check(0.6, 600, plant.state, holding(plant), q) is None   # it holds
    assert watch.tripped and watch.stop is stop


def test_a_drive_held_at_its_limit_for_too_long_stops_the_arms(plant):
    """The time at the limit counts net of the breaks since the drive was last free."""
    watch = monitor(plant, saturation_time=0.5)
    commands = holding(plant)
    limit = plant.arms['leader'].torque_limits
    saturated = dict(commands, leader=np.where(np.arange(6) == 5, limit, 0.0))
    for k in range(500):                  # 0.499 s at the limit: the paper's spells
        assert watch.check(k * 1e-3, k, plant.state, saturated, None) is None
    for k in range(500, 801):             # a 0.3 s break drains 0.3 s: 0.198 s left
        assert watch.check(k * 1e-3, k, plant.state, commands, None) is None
    for k in range(801, 1103):            # 0.198 s + 0.301 s < 0.5 s
        assert watch.check(k * 1e-3, k, plant.state, saturated, None) is None
    stop = watch.check(1.103, 1103, plant.state, saturated, None)
    assert stop is not None and 'leader drives' in stop.reason and 'net' in stop.reason
    assert watch.saturated_steps['leader'] == 500 + 303 and watch.saturated_steps['follower'] == 0


@pytest.mark.parametrize('on, off, trips', [(4, 1, True), (1, 1, False), (2, 3, False)])
def test_a_drive_that_chatters_at_its_limit_stops_the_arms_when_it_is_at_it_more_than_not(
        plant, on, off, trips):
    """At the limit `on` steps of every `on + off` for 5 s: more on than off fills the
    bucket (the twin's diverging follower under real timing), less never does."""
    watch = monitor(plant, saturation_time=0.5)
    commands = holding(plant)
    limit = plant.arms['follower'].torque_limits
    saturated = dict(commands, follower=limit.copy())
    stop = None
    for k in range(5000):
        stop = watch.check(k * 1e-3, k, plant.state,
                           saturated if k % (on + off) < on else commands, None)
        if stop is not None:
            break
    assert (stop is not None) == trips
    if trips:                             # net 2 ms in 5 (3 on, 1 off): 0.5 s at 1.25 s
        assert 'follower drives' in stop.reason and 1.2 < stop.time < 1.3


def test_a_grasp_wrench_past_what_the_object_takes_stops_the_arms(plant):
    state = plant.state
    arms = dict(state.arms)
    arms['follower'] = replace(arms['follower'],
                               true_wrench=np.array([0.0, 0.0, 1200.0, 0.0, 0.0, 0.0]))
    stop = monitor(plant).check(1.0, 1000, replace(state, arms=arms), holding(plant), None)
    assert stop is not None and 'follower grasp carries 1200.0 N' in stop.reason


def test_a_joint_outside_its_position_limits_stops_the_arms(plant):
    """At its limit is inside; a hair past it trips, naming the arm and the joint."""
    state = plant.state
    low, high = plant.arms['follower'].position_limits
    for q5, trips in ((high[4], False), (np.nextafter(high[4], np.inf), True),
                      (low[4], False), (low[4] - 1e-9, True)):
        arms = dict(state.arms)
        q = arms['follower'].q.copy()
        q[4] = q5
        arms['follower'] = replace(arms['follower'], q=q)
        stop = monitor(plant).check(1.0, 1000, replace(state, arms=arms), holding(plant), None)
        assert (stop is not None) == trips, (q5, stop)
        if trips:
            assert stop.reason.startswith('follower joint 5 is at '), stop.reason
            assert f'outside its limits [{math.degrees(low[4]):.1f}, ' in stop.reason
    off = monitor(plant, joint_limits=False).check(1.0, 1000, replace(state, arms=arms),
                                                   holding(plant), None)
    assert off is None


def test_a_state_that_is_not_finite_stops_the_arms(plant):
    state = plant.state
    arms = dict(state.arms)
    qd = arms['leader'].qd.copy()
    qd[2] = np.nan
    arms['leader'] = replace(arms['leader'], qd=qd)
    stop = monitor(plant).check(0.0, 0, replace(state, arms=arms), holding(plant), None)
    assert stop is not None and 'not finite' in stop.reason


def test_a_bound_set_to_zero_is_off(plant):
    watch = monitor(plant, position_error=0.0, saturation_time=0.0, grasp_force=0.0,
                    grasp_torque=0.0)
    q = plant.state.arms['leader'].q + 1.0
    limit = plant.arms['leader'].torque_limits
    for k in range(3000):
        assert watch.check(k * 1e-3, k, plant.state, {'leader': limit, 'follower': None},
                           q) is None


def test_the_verdict_says_which_bound_a_run_left_and_exits_by_it():
    delta = 1e-4
    ok = run_verdict(1.09e-4, delta, 0.94, {'leader': 0, 'follower': 0})
    assert ok['verdict'] == 'within_bounds' and ok['reasons'] == []     # within 10 %
    degraded = run_verdict(2e-4, delta, 1.9, {'leader': 365, 'follower': 0},
                           time_past_bound=0.95)
    assert degraded['verdict'] == 'degraded'
    assert degraded['reasons'] == ['eps max 2.00 delta for 0.950 s',
                                   'leader at a torque limit in 365 steps']
    assert degraded['eps_max_in_delta'] == pytest.approx(2.0)
    stop = {'reason': 'the leader drives ...', 'time_s': 1.2, 'step': 300}
    stopped = run_verdict(5e-3, delta, 9.0, {'leader': 300, 'follower': 0}, stop)
    assert stopped['verdict'] == 'protective_stop' and stopped['protective_stop'] == stop
    failed = run_verdict(1e-5, delta, 0.1, {}, stop, failure='nodes died at start')
    assert failed['verdict'] == 'failed' and failed['reasons'] == ['nodes died at start']
    assert [EXIT_CODES[v['verdict']] for v in (ok, degraded, stopped, failed)] == [0, 3, 4, 1]


def test_a_state_is_checked_with_its_own_reference_or_the_last_one_carried_forward():
    from dualarm_sim.safety import References

    references = References(keep=4, max_age=0.1)
    assert references.at(0) is None
    q, qd = np.array([0.0, 1.0]), np.array([2.0, -1.0])
    references.add(4_000_000, q, qd)
    assert references.at(4_000_000) is q
    # a state 8 ms later whose reference has not come: carried forward by its velocity
    np.testing.assert_allclose(references.at(12_000_000), [0.016, 0.992])
    assert references.at(200_000_000) is None                  # 0.196 s old: none
    for k in range(2, 7):
        references.add(k * 4_000_000, q + k, qd)
    assert references.at(4_000_000) is None                     # dropped: kept four


def test_the_checks_in_floats_are_the_array_checks():
    """_at_limit and the wrench norms: what np.any(|c| >= limit) and sqrt(w @ w) say."""
    from dualarm_sim.safety import _at_limit
    rng = np.random.default_rng(5)
    limits = np.array([1.0, 2.0, 3.0, 1.0, 0.5, 0.5])
    for _ in range(300):
        command = rng.normal(size=6) * 2.0
        command[rng.integers(6)] = rng.choice([np.nan, limits[0], -limits[0], 0.0])
        assert _at_limit(command, limits.tolist()) == bool(np.any(np.abs(command) >= limits))
        wrench = rng.normal(size=6) * 10.0 ** rng.uniform(-3, 3, size=6)
        f0, f1, f2, n0, n1, n2 = wrench.tolist()
        assert math.sqrt(f0 * f0 + f1 * f1 + f2 * f2) == math.sqrt(wrench[:3] @ wrench[:3])
        assert math.sqrt(n0 * n0 + n1 * n1 + n2 * n2) == math.sqrt(wrench[3:] @ wrench[3:])


def test_the_position_error_is_the_placements_distance_to_the_bit(plant):
    """SafetyMonitor.position_error: np.linalg.norm of the placements' difference."""
    watch = monitor(plant)
    leader = plant.arms['leader']
    rng = np.random.default_rng(6)
    q = plant.state.arms['leader'].q
    for _ in range(50):
        a, b = q + rng.normal(scale=0.1, size=6), q + rng.normal(scale=0.1, size=6)
        expected = float(np.linalg.norm(leader.placement(a).translation
                                        - leader.placement(b).translation))
        assert watch.position_error(a, b) == expected
