"""The parameter layout of Eq. 19 and the parallel-axis theorem of Eq. 16."""

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.estimation.consistency import (
    _UNIT_PSEUDO_INERTIAS,
    _boundary_projection,
    clip_to_consistent,
    is_physically_consistent,
    project_to_consistent,
    pseudo_inertia,
)
from dualarm_control.estimation.least_squares import RecursiveEstimator, batch_estimate
from dualarm_control.estimation.regressor import (
    centroid_to_leader,
    combined_wrench,
    inertia_about_origin,
    parameter_vector,
    regressor,
    skew,
    split_parameter_vector,
)
from dualarm_control.estimation.uncertainty import serial_correlation_factor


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


def regressor_by_products(a, w, dw, g):
    """Eqs. 14 and 17 as matrix products: [f; N] = W L (the reference of the written-out W)."""
    def inertia_operator(v):                  # I v = L(v) [Ixx, Ixy, Ixz, Iyy, Iyz, Izz]
        x, y, z = v
        return np.array([[x, y, z, 0, 0, 0], [0, x, 0, y, z, 0], [0, 0, x, 0, y, z]])

    rows = np.zeros((6, 10))
    rows[:3, 0] = a - g
    rows[:3, 1:4] = skew(dw) + skew(w) @ skew(w)
    rows[3:, 1:4] = skew(g - a)
    rows[3:, 4:] = inertia_operator(dw) + skew(w) @ inertia_operator(w)
    return rows


def test_eq_19_regressor_is_the_products_of_eqs_14_and_17_entry_by_entry():
    for _ in range(200):
        a, w, dw, g = RNG.normal(size=(4, 3)) * 5
        assert_allclose(regressor(a, w, dw, g), regressor_by_products(a, w, dw, g),
                        rtol=0, atol=1e-12)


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


def second_moment(inertia):
    """Sigma_c = tr(I_c)/2 E - I_c."""
    return 0.5 * np.trace(inertia) * np.eye(3) - inertia


def inconsistent_body():
    """A 2 kg body whose Sigma_c has one eigenvalue -0.002 kg m^2 (Izz > Ixx + Iyy)."""
    rotation = pin.utils.rotate('y', 0.4) @ pin.utils.rotate('z', -0.7)
    sigma = rotation @ np.diag([0.02, 0.05, -0.002]) @ rotation.T
    return parameter_vector(2.0, np.array([0.1, -0.2, 0.05]), np.trace(sigma) * np.eye(3) - sigma)


def mahalanobis(move, covariance):
    return float(np.sqrt(move @ np.linalg.solve(covariance, move)))


def test_clip_keeps_mass_and_com_and_clips_the_second_moment():
    parameters = inconsistent_body()
    assert not is_physically_consistent(parameters)
    clipped = clip_to_consistent(parameters, floor=1e-6)
    assert is_physically_consistent(clipped)
    mass, com, inertia = split_parameter_vector(clipped)
    assert mass == pytest.approx(2.0)
    assert_allclose(com, [0.1, -0.2, 0.05], atol=1e-12)
    eigenvalues = np.linalg.eigvalsh(second_moment(inertia))
    assert_allclose(eigenvalues, [0.05e-6, 0.02, 0.05], rtol=1e-9, atol=1e-12)
    _, parameters_ok = random_body()
    assert_allclose(clip_to_consistent(parameters_ok), parameters_ok, rtol=1e-12, atol=1e-14)
    with pytest.raises(ValueError, match='mass'):
        clip_to_consistent(-parameters_ok)


def test_projection_in_the_frobenius_metric_of_sigma_c_is_the_eigen_clip():
    # m and c known (tiny variance), the inertia entries weighted so that the distance is
    # the Frobenius norm of Sigma_c's change: the nearest consistent point is then Sigma_c
    # with its negative eigenvalue set to 0, and the distance that eigenvalue over 1e-3
    parameters = inconsistent_body()
    to_sigma = np.array([[-0.5, 0, 0, 0.5, 0, 0.5], [0, -1, 0, 0, 0, 0], [0, 0, -1, 0, 0, 0],
                         [0.5, 0, 0, -0.5, 0, 0.5], [0, 0, 0, 0, -1, 0],
                         [0.5, 0, 0, 0.5, 0, -0.5]])        # Sigma's upper entries from I's
    frobenius = np.diag([1.0, 2.0, 2.0, 1.0, 2.0, 1.0])
    covariance = np.zeros((10, 10))
    covariance[:4, :4] = 1e-16 * np.eye(4)
    covariance[4:, 4:] = 1e-6 * np.linalg.inv(to_sigma.T @ frobenius @ to_sigma)
    projected, distance = project_to_consistent(parameters, covariance)
    assert is_physically_consistent(projected)
    assert distance == pytest.approx(0.002 / 1e-3, rel=1e-6)
    assert_allclose(projected, clip_to_consistent(parameters, floor=0.0), rtol=0, atol=1e-9)


def test_projection_is_the_nearest_consistent_point_in_the_covariance_metric():
    rng = np.random.default_rng(5)
    parameters = inconsistent_body()
    factor = rng.normal(size=(10, 10))
    covariance = 1e-6 * (factor @ factor.T + 0.1 * np.eye(10))
    projected, distance = project_to_consistent(parameters, covariance)
    assert is_physically_consistent(projected)
    assert distance == pytest.approx(mahalanobis(projected - parameters, covariance), rel=1e-9)
    # no better than the clip (which is consistent too) ...
    assert distance < mahalanobis(clip_to_consistent(parameters) - parameters, covariance)
    # ... nor than any consistent point near the result (the minimum is unique: convex)
    steps = rng.normal(size=(4000, 10)) @ np.linalg.cholesky(covariance).T * 0.05
    probes = [projected + step for step in steps]
    nearer = [mahalanobis(probe - parameters, covariance) for probe in probes
              if is_physically_consistent(probe)]
    assert len(nearer) > 100 and min(nearer) >= distance - 1e-6
    # a consistent L does not move; no mass, no rigid body near
    _, body = random_body()
    same, zero = project_to_consistent(body, covariance)
    assert zero == 0.0 and np.array_equal(same, body)
    with pytest.raises(ValueError, match='mass'):
        project_to_consistent(-body, covariance)


def test_projection_from_the_previous_one_is_the_same_point_by_a_certified_shortcut():
    # a stream of estimates: each projection starts from the one before (the estimator's
    # use). The boundary's optimality conditions then hold at the result (certified
    # optimal: lambda > 0, J's other eigenvalues > 0), and it is the barrier's point.
    rng = np.random.default_rng(11)
    factor = rng.normal(size=(10, 10))
    covariance = 1e-6 * (factor @ factor.T + 0.1 * np.eye(10))
    base = inconsistent_body()
    guess = None
    for k in range(6):
        parameters = base + 1e-4 * k * rng.normal(size=10)
        cold, cold_distance = project_to_consistent(parameters, covariance)
        warm, warm_distance = project_to_consistent(parameters, covariance, guess=guess)
        assert is_physically_consistent(warm)
        # the same point; no farther (the barrier stops near, not on, the boundary)
        assert mahalanobis(warm - cold, covariance) < 1e-6
        assert cold_distance * (1 - 1e-6) <= warm_distance <= cold_distance * (1 + 1e-9)
        assert warm_distance == pytest.approx(mahalanobis(warm - parameters, covariance),
                                              rel=1e-9)
        if guess is not None:                # the shortcut itself converged and certified
            scale = np.sqrt(np.diag(covariance))
            eigenvalues, vectors = np.linalg.eigh(covariance / np.outer(scale, scale))
            metric = (vectors / eigenvalues) @ vectors.T
            z = _boundary_projection(
                metric, _UNIT_PSEUDO_INERTIAS * scale[:, None, None],
                pseudo_inertia(parameters).reshape(16), (guess - parameters) / scale)
            assert z is not None
            assert_allclose(parameters + scale * z, warm, rtol=0, atol=1e-12)
        guess = warm


def test_projection_from_a_bad_guess_falls_back_to_the_barrier():
    rng = np.random.default_rng(12)
    factor = rng.normal(size=(10, 10))
    covariance = 1e-6 * (factor @ factor.T + 0.1 * np.eye(10))
    parameters = inconsistent_body()
    cold, cold_distance = project_to_consistent(parameters, covariance)
    _, body = random_body()
    for guess in (body, -body, np.full(10, np.nan), parameters, 1e6 * body):
        warm, distance = project_to_consistent(parameters, covariance, guess=guess)
        assert is_physically_consistent(warm)
        assert mahalanobis(warm - cold, covariance) < 1e-6
        assert cold_distance * (1 - 1e-6) <= distance <= cold_distance * (1 + 1e-9)


def ar1(rng, count, columns, rho):
    """A unit-variance AR(1) series: x_k = rho x_{k-1} + sqrt(1 - rho^2) w_k."""
    series = np.empty((count, columns))
    series[0] = rng.normal(size=columns)
    drive = rng.normal(size=(count, columns)) * np.sqrt(1.0 - rho * rho)
    for k in range(1, count):
        series[k] = rho * series[k - 1] + drive[k]
    return series


def test_serial_correlation_factor_by_batch_means():
    rng = np.random.default_rng(11)
    white = rng.normal(size=(2000, 6))
    # white: each axis's tau ~ 1 +- sqrt(2 / 44); the largest of six stays below 1.6
    assert 1.0 <= serial_correlation_factor(white) < 1.6
    assert serial_correlation_factor(white, batch=1) == 1.0        # batch 1: white taken
    # AR(1), rho 0.9, on one axis only: tau = (1 + rho) / (1 - rho) = 19, less the batch
    # means' bias 2 rho / (B (1 - rho)^2) = 4 at B = 44, is the factor (the largest axis)
    correlated = white.copy()
    correlated[:, 3] = ar1(rng, 2000, 1, 0.9)[:, 0]
    assert 11.0 < serial_correlation_factor(correlated) < 21.0
    # too few batches, or nothing to measure: 1
    assert serial_correlation_factor(correlated[:50]) == 1.0
    assert serial_correlation_factor(np.zeros((2000, 6))) == 1.0


def test_serial_correlation_longer_than_sqrt_n_batches_is_followed():
    # AR(1), rho 0.99 (tau = 199): batches of sqrt(2000) = 44 can count at most about 44;
    # the batch length doubles while the factor is a third of it, up to 2000 / 10 samples
    rng = np.random.default_rng(5)
    slow = ar1(rng, 2000, 6, 0.99)
    fixed = serial_correlation_factor(slow, batch=44)
    chosen = serial_correlation_factor(slow)
    assert fixed < 44.0 and chosen > 2.0 * fixed
    # a smooth deterministic error (a model's, noise-free): as long as the series allows
    smooth = np.sin(np.linspace(0.0, 3.0, 2000))[:, None] * np.ones((1, 6))
    assert serial_correlation_factor(smooth) > 150.0
    # white residuals keep sqrt(n): the same factor as batches of 44 give
    white = rng.normal(size=(2000, 6))
    assert serial_correlation_factor(white) == serial_correlation_factor(white, batch=44)
