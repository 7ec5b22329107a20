"""Each equation of Section 3 against hand-worked cases (compensation.py)."""

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose
import pytest

from dualarm_control.compensation import (
    ForceCompensation,
    OverloadDetector,
    compensating_torque,
    damped_transpose_inverse,
    follower_capacity,
    follower_wrench_from_torque,
    modified_dynamics,
    motion_direction,
    overloaded,
    split_torque,
    torque_correction_norm,
    torque_direction,
)
from dualarm_sim.closed_loop import run_scenario, scenario_values

E = np.eye(6)
SCENARIOS = Path(__file__).resolve().parents[1] / 'scenarios'


def test_eq_23_24_overload_and_its_hysteresis():
    assert overloaded(np.zeros(6, bool), 2e-4, 1e-4)                # eps > delta
    assert overloaded(np.array([0, 0, 0, 0, 0, 1], bool), 0.0, 1e-4)  # a joint at limit
    assert not overloaded(np.zeros(6, bool), 1e-4, 1e-4)             # at the bound: no
    detector = OverloadDetector(bound=1e-4, release_fraction=0.5, release_steps=3)
    free = np.zeros(6, bool)
    assert detector.update(free, 2e-4)
    assert detector.update(free, 0.8e-4)          # below delta, above half: still on
    for _ in range(2):
        assert detector.update(free, 0.1e-4)      # calm, but not for 3 steps yet
    assert not detector.update(free, 0.1e-4)      # third calm step: off


def test_eq_25_magnitude():
    jacobian = 2.0 * E
    # |J^T kp eps| with kp = 10 N/m, eps = (3, 4, 0) mm: 2 * 10 * 5e-3 = 0.1 N m
    assert torque_correction_norm(jacobian, np.array([3e-3, 4e-3, 0.0]), 10.0) == \
        pytest.approx(0.1)
    assert torque_correction_norm(jacobian, np.zeros(3), 10.0) == 0.0    # zero error


def test_eq_39_signs():
    jacobian = E
    w2 = np.array([1.0, 0, 0, 0, 0, 0])          # the follower pushes the object along x
    assert_allclose(modified_dynamics(np.full(6, 5.0), jacobian, w2), [4, 5, 5, 5, 5, 5])


def test_eq_35_37_directions():
    g = np.array([0, 0, -9.81])
    assert_allclose(motion_direction(np.zeros(6), np.zeros(6), g), [0, 0, 1, 0, 0, 0])
    a = np.array([3.0, 0, 0, 0, 4.0, 0])
    assert_allclose(motion_direction(a, np.zeros(6), np.zeros(3)), a / 5)
    v = np.array([0, 1.0, 0, 0, 0, 0])
    assert_allclose(motion_direction(np.zeros(6), v, np.zeros(3)), v)   # no acceleration
    assert motion_direction(np.zeros(6), np.zeros(6), np.zeros(3)) is None
    jacobian = np.diag([1.0, 2.0, 1.0, 1.0, 1.0, 1.0])
    assert_allclose(torque_direction(jacobian, v), [0, 1.0, 0, 0, 0, 0])
    assert torque_direction(jacobian, None) is None


def test_eq_42_46_split_and_direction_both_signs_of_b2():
    u = E[0]
    b1_prime = np.array([3.0, 4.0, 0, 0, 0, 0])
    split = split_torque(b1_prime, u)
    assert split.b1 == pytest.approx(3.0) and split.b2 == pytest.approx(4.0)
    assert_allclose(split.v, E[1])
    turned = split_torque(b1_prime, u, previous_v=-E[1])
    assert turned.b2 == pytest.approx(-4.0)
    assert_allclose(turned.v, -E[1])
    # Eq. 46 gives the same dT1 either way: against the part of B1' off the motion
    assert_allclose(compensating_torque(split, 1.5), [0, -1.5, 0, 0, 0, 0])
    assert_allclose(compensating_torque(turned, 1.5), [0, -1.5, 0, 0, 0, 0])
    # B1' along the motion: nothing to compensate (and no direction)
    along = split_torque(2.0 * u, u)
    assert along.v is None and compensating_torque(along, 1.0) is None
    # no motion direction: all of B1' is "orthogonal"
    assert split_torque(b1_prime, None).b2 == pytest.approx(5.0)


def test_eq_26_damped_inverse_and_the_follower_wrench():
    rng = np.random.default_rng(26)
    jacobian = rng.normal(size=(6, 6))
    torque = rng.normal(size=6)
    wrench = damped_transpose_inverse(jacobian, torque, damping=0.0)
    assert_allclose(jacobian.T @ wrench, torque, atol=1e-9)
    # the follower's wrench on the object changes the leader's torque by exactly dT1
    added = follower_wrench_from_torque(jacobian, torque, damping=0.0)
    assert_allclose(-jacobian.T @ added, torque, atol=1e-9)
    # a singular Jacobian (a wrist lock: two equal columns) stays bounded with damping
    singular = jacobian.copy()
    singular[:, 5] = singular[:, 4]
    damped = damped_transpose_inverse(singular, torque, damping=0.05)
    assert np.all(np.isfinite(damped)) and np.linalg.norm(damped) < 1e3


def test_one_step_of_the_supervisor_law():
    law = ForceCompensation(bound=1e-4, kp=1e4, damping=0.0)
    jacobian = E
    calm = law.update(jacobian, np.zeros(3), np.zeros(6, bool), np.ones(6), np.zeros(6),
                      np.array([1.0, 0, 0, 0, 0, 0]), np.zeros(6), np.zeros(3))
    assert not calm.active and not calm.follower_wrench.any()
    error = np.array([0.0, 2e-4, 0.0])                      # 0.2 mm: past delta
    b1 = np.array([3.0, 4.0, 0, 0, 0, 0])
    result = law.update(jacobian, error, np.zeros(6, bool), b1, np.zeros(6),
                        np.array([1.0, 0, 0, 0, 0, 0]), np.zeros(6), np.zeros(3))
    assert result.active
    assert result.torque_correction_norm == pytest.approx(1e4 * 2e-4)   # Eq. 25: 2 N m
    assert_allclose(result.torque_correction, [0, -2.0, 0, 0, 0, 0])     # against b2
    # and the leader's torque off the motion shrinks by it: T1' = T1 + dT1 (Eq. 41)
    assert_allclose(b1 - jacobian.T @ result.follower_wrench, [3.0, 2.0, 0, 0, 0, 0])


def test_follower_capacity_is_the_largest_scale_within_every_limit():
    bias = np.array([1.0, -2.0, 0.0])
    jacobian_t = np.array([[1.0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]])
    capacity = follower_capacity(bias, jacobian_t, np.array([10.0, 10.0, 1.0]), 0.9)
    assert capacity(np.array([4.0, 0, 0, 0, 0, 0])) == 1.0          # 5 of 9 N m
    assert capacity(np.array([16.0, 0, 0, 0, 0, 0])) == 0.5         # 1 + 0.5 16 = 9
    assert capacity(np.array([0, -14.0, 0, 0, 0, 0])) == 0.5        # -2 - 0.5 14 = -9
    # a joint already past its bound allows no push further out, but a push back in
    over = follower_capacity(np.array([12.0, 0.0, 0.0]), jacobian_t, np.full(3, 10.0), 0.9)
    assert over(np.array([1.0, 0, 0, 0, 0, 0])) == 0.0
    assert over(np.array([-1.0, 0, 0, 0, 0, 0])) == 1.0


def test_strategy_two_with_gravity_asks_the_follower_only_what_it_can_give():
    """The 8 kg bar with gravity: unloading the leader takes the bar's whole moment on the
    follower's wrist. Without the capacity check the follower saturated, its force loop
    lost the load and the loop diverged (leader 397x its limit, eps 1 m, measured); with
    it the follower stays inside its limits and the leader's error stays millimetric."""
    values = scenario_values(SCENARIOS / 'heavy_gravity.yaml')
    summary = run_scenario(values, strategy='force_compensation')
    assert summary['follower_torque_over_limit_max'] < 1.0
    assert summary['leader_torque_over_limit_max'] < 1.3     # the start, when the load sags
    assert summary['leader_position_error_max_m'] < 5e-3
