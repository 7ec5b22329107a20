"""The parameter layout of Eq. 19 and the parallel-axis theorem of Eq. 16."""

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.estimation import (
    inertia_about_origin,
    parameter_vector,
    split_parameter_vector,
)


def test_parallel_axis_matches_a_point_mass_by_hand():
    # a point mass of 2 kg at (0, 0, 3): about the origin Ixx = Iyy = 2 * 9, Izz = 0
    inertia = inertia_about_origin(2.0, np.array([0.0, 0.0, 3.0]), np.zeros((3, 3)))
    assert_allclose(inertia, np.diag([18.0, 18.0, 0.0]))


def test_parameter_vector_matches_pinocchio_and_splits_back():
    for _ in range(10):
        body = pin.Inertia.Random()
        mass, com, inertia_com = body.mass, body.lever.copy(), body.inertia.copy()
        parameters = parameter_vector(mass, com, inertia_com)
        # pinocchio's order: m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz about the origin
        pinocchio = body.toDynamicParameters()
        assert_allclose(parameters[:4], pinocchio[:4], atol=1e-12)
        assert_allclose(parameters[4:], pinocchio[[4, 5, 7, 6, 8, 9]], atol=1e-12)
        back = split_parameter_vector(parameters)
        assert back[0] == pytest.approx(mass)
        assert_allclose(back[1], com, atol=1e-12)
        assert_allclose(back[2], inertia_com, atol=1e-12)


def test_split_refuses_a_massless_vector():
    with pytest.raises(ValueError, match='mass'):
        split_parameter_vector(np.zeros(10))


from dualarm_control.estimation import (  # noqa: E402
    RecursiveEstimator,
    batch_estimate,
    centroid_to_leader,
    combined_wrench,
    is_physically_consistent,
    regressor,
)

RNG = np.random.default_rng(19)
GRAVITY = np.array([0.0, 0.0, -9.81])


def random_body():
    """A random box: mass, centre of mass, inertia about it in random axes (consistent)."""
    mass = RNG.uniform(0.5, 10.0)
    a, b, c = RNG.uniform(0.05, 1.0, 3)
    principal = mass / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    rotation = pin.exp3(RNG.normal(size=3))
    inertia = rotation @ principal @ rotation.T
    body = pin.Inertia(mass, RNG.normal(size=3) * 0.3, inertia)
    return body, parameter_vector(body.mass, body.lever, body.inertia)


def test_eq_19_regressor_matches_pinocchio_newton_euler():
    for _ in range(20):
        body, parameters = random_body()
        v, w = RNG.normal(size=3), RNG.normal(size=3)
        a, dw = RNG.normal(size=3), RNG.normal(size=3)     # classical linear acceleration
        g = RNG.normal(size=3)
        velocity = pin.Motion(v, w)
        # pinocchio's spatial acceleration: classical minus w x v, and gravity as an
        # upward acceleration of the frame
        spatial = pin.Motion(a - np.cross(w, v) - g, dw)
        expected = (body * spatial + velocity.cross(body * velocity)).vector
        assert_allclose(regressor(a, w, dw, g) @ parameters, expected, atol=1e-10)


def synthetic(parameters, count):
    regressors, wrenches = [], []
    for _ in range(count):
        w_i = regressor(RNG.normal(size=3), RNG.normal(size=3), RNG.normal(size=3), GRAVITY)
        regressors.append(w_i)
        wrenches.append(w_i @ parameters)
    return np.array(regressors), np.array(wrenches)


def test_batch_least_squares_recovers_the_10_parameters():
    _, parameters = random_body()
    regressors, wrenches = synthetic(parameters, 50)
    estimate = batch_estimate(regressors, wrenches)
    assert_allclose(estimate.parameters, parameters, rtol=1e-9, atol=1e-9)
    assert estimate.identifiable and estimate.consistent and estimate.samples == 50
    assert estimate.condition_number < 100
    assert np.all(estimate.std < 1e-6)


def test_two_configurations_are_enough_and_one_is_not():
    _, parameters = random_body()
    regressors, wrenches = synthetic(parameters, 2)              # 12 equations, 10 unknowns
    assert_allclose(batch_estimate(regressors, wrenches).parameters, parameters, rtol=1e-8,
                    atol=1e-8)
    assert not batch_estimate(regressors[:1], wrenches[:1]).identifiable


def test_a_static_pose_and_a_pure_translation_are_ill_conditioned():
    _, parameters = random_body()
    static = np.array([regressor(np.zeros(3), np.zeros(3), np.zeros(3), GRAVITY)] * 20)
    estimate = batch_estimate(static, static @ parameters)
    assert not estimate.identifiable and estimate.condition_number > 1e8
    translation = np.array([regressor(RNG.normal(size=3), np.zeros(3), np.zeros(3), GRAVITY)
                            for _ in range(20)])
    assert not batch_estimate(translation, translation @ parameters).identifiable


def test_recursive_estimator_converges_to_the_batch_answer():
    _, parameters = random_body()
    regressors, wrenches = synthetic(parameters, 200)
    rls = RecursiveEstimator(forgetting=1.0, initial_covariance=1e8)
    for w_i, f_i in zip(regressors, wrenches, strict=True):
        rls.update(w_i, f_i)
    assert_allclose(rls.parameters, parameters, rtol=1e-5, atol=1e-5)
    assert rls.samples == 200
    with pytest.raises(ValueError, match='forgetting'):
        RecursiveEstimator(forgetting=1.5)


def test_physical_consistency():
    _, parameters = random_body()
    assert is_physically_consistent(parameters)
    negative = parameters.copy()
    negative[0] = -1.0
    assert not is_physically_consistent(negative)
    # a rod's inertia that breaks the triangle inequality: Ixx > Iyy + Izz about the CoM
    broken = parameter_vector(1.0, np.zeros(3), np.diag([1.0, 0.1, 0.1]))
    assert not is_physically_consistent(broken)


def test_eqs_7_8_and_22_signs():
    # the leader's sensor 1 m along the follower's x, same axes; each reads 5 N down
    reading = np.array([0.0, 0.0, -5.0, 0.0, 0.0, 0.0])
    wrench = combined_wrench(reading, reading, np.array([1.0, 0.0, 0.0]), np.eye(3))
    # the arms hold the load up with 10 N; the leader's 5 N at x = 1 m gives a moment -5 y
    assert_allclose(wrench, [0, 0, 10.0, 0, -5.0, 0])
    assert_allclose(centroid_to_leader(np.array([1.0, 0, 0]), np.array([0.4, 0.1, 0])),
                    [0.6, -0.1, 0])
