"""The streaming load estimator: differentiation, kinematics, bias, status, and the plant."""

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.arm_model import load_arm
from dualarm_control.estimation import combined_wrench, parameter_vector, regressor, skew
from dualarm_control.load_estimator import (
    CONVERGED,
    FROZEN,
    ILL_CONDITIONED,
    EstimatorSettings,
    LoadEstimator,
    Sample,
    savitzky_golay_coefficients,
    wrench_noise_covariance,
)

DT = 1e-3
FOLLOWER_BASE = pin.SE3(np.eye(3), np.array([0.8, 0.0, 0.3]))
MASS, COM = 3.0, np.array([0.05, -0.1, 0.3])
INERTIA = np.array([[0.05, 0.01, 0.0], [0.01, 0.08, -0.005], [0.0, -0.005, 0.04]])


def arms():
    return load_arm('puma560', 'leader_'), load_arm('puma560', 'follower_',
                                                      base_placement=FOLLOWER_BASE)


def cubic_motion(k, q0, coefficients):
    """q = q0 + c1 t + c2 t^2 + c3 t^3 per joint: velocities quadratic, so S-G is exact."""
    t = k * DT
    c1, c2, c3 = coefficients
    return q0 + c1 * t + c2 * t * t + c3 * t ** 3, c1 + 2 * c2 * t + 3 * c3 * t * t, \
        2 * c2 + 6 * c3 * t


def synthetic_samples(n, *, bias=None, seed=0, still=False):
    """Samples whose wrenches are Eq. 19 exactly for the follower's motion (plus ``bias``
    on the combined wrench), split between the sensors with a random internal wrench."""
    rng = np.random.default_rng(seed)
    bias = np.zeros(6) if bias is None else bias
    leader, follower = arms()
    parameters = parameter_vector(MASS, COM, INERTIA)
    fq0 = np.deg2rad([90.0, -74.0, 210.0, 90.0, 90.0, 43.0])
    lq0 = np.deg2rad([-90.0, -90.0, 0.0, 0.0, 90.0, 90.0])
    f_coefficients = [np.zeros(6)] * 3 if still else list(rng.normal(0, [[0.5], [1.0],
                                                                          [2.0]], (3, 6)))
    l_coefficients = [np.zeros(6)] * 3 if still else list(rng.normal(0, 0.3, (3, 6)))
    samples = []
    gravity = follower.gravity
    for k in range(n):
        fq, fqd, fqdd = cubic_motion(k, fq0, f_coefficients)
        lq, lqd, _ = cubic_motion(k, lq0, l_coefficients)
        placement, twist, acceleration = follower.frame_motion(fq, fqd, fqdd,
                                                               follower.sensor_frame)
        y = regressor(acceleration[:3], twist[3:], acceleration[3:],
                      placement.rotation.T @ gravity) @ parameters + bias
        followerMleader = placement.actInv(leader.placement(lq, leader.sensor_frame))
        internal = rng.normal(0, 5.0, 6)
        # y = -(w2 + A w1): pick w2, solve w1
        rotation, r = followerMleader.rotation, followerMleader.translation
        w2 = internal
        f1 = rotation.T @ (-(y[:3] + w2[:3]))
        n1 = rotation.T @ (-(y[3:] + w2[3:]) - skew(r) @ (rotation @ f1))
        w1 = np.concatenate([f1, n1])
        assert_allclose(combined_wrench(w1, w2, r, rotation), y, atol=1e-9)
        samples.append(Sample(k * 1_000_000, lq, lqd, fq, fqd, w1, w2))
    return samples, parameters


def test_savitzky_golay_is_exact_for_a_quadratic_and_has_no_delay():
    rows = savitzky_golay_coefficients(3, DT)
    t = (np.arange(-3, 4)) * DT + 0.7
    signal = 2.0 - 3.0 * t + 5.0 * t * t
    assert_allclose(rows[0] @ signal, 2.0 - 3.0 * 0.7 + 5.0 * 0.49, rtol=1e-10)
    assert_allclose(rows[1] @ signal, -3.0 + 10.0 * 0.7, rtol=1e-8)


def test_noise_covariance_of_the_combined_wrench_by_monte_carlo():
    rng = np.random.default_rng(1)
    rotation = pin.utils.rotate('z', 0.4) @ pin.utils.rotate('x', -1.1)
    r = np.array([0.3, -0.5, 0.2])
    s1, s2 = np.array([0.05] * 3 + [0.002] * 3), np.array([0.04] * 3 + [0.003] * 3)
    draws = np.array([combined_wrench(rng.normal(0, s1), rng.normal(0, s2), r, rotation)
                      for _ in range(40000)])
    expected = wrench_noise_covariance(s1, s2, r, rotation)
    assert_allclose(np.cov(draws.T), expected, atol=0.03 * np.max(np.abs(expected)))


@pytest.mark.parametrize('estimate_bias', [False, True])
def test_noise_free_samples_give_the_10_parameters(estimate_bias):
    bias = np.array([1.0, -2.0, 0.5, 0.1, -0.05, 0.2]) if estimate_bias else np.zeros(6)
    samples, parameters = synthetic_samples(400, bias=bias)
    estimator = LoadEstimator(*arms(), EstimatorSettings(estimate_bias=estimate_bias,
                                                         filter_half_window=3))
    for sample in samples:
        estimator.add(sample)
    estimate = estimator.estimate()
    assert estimate.samples == 400 - 6
    assert_allclose(estimate.parameters, parameters, rtol=1e-9, atol=1e-9)
    assert_allclose(estimate.bias, bias, atol=1e-8)
    assert_allclose(estimate.mass, MASS, rtol=1e-9)
    assert_allclose(estimate.com, COM, atol=1e-9)
    assert_allclose(estimate.inertia, INERTIA, atol=1e-8)
    assert estimate.status == CONVERGED and estimate.consistent
    assert np.all(estimate.residual_rms < 1e-5)     # sums of squares: sqrt(eps) |y| floor
    assert_allclose(estimator.latest_parameters(), parameters, rtol=1e-9, atol=1e-9)


def test_the_kinematics_go_with_the_stamp_of_the_window_centre():
    samples, parameters = synthetic_samples(100)
    estimator = LoadEstimator(*arms(), EstimatorSettings(filter_half_window=2,
                                                         estimate_bias=False))
    for sample in samples:
        estimator.add(sample)
    assert estimator.estimate().stamp_ns == samples[-3].stamp_ns


def test_a_delayed_wrench_is_paired_with_its_kinematics():
    samples, parameters = synthetic_samples(300)
    late = [Sample(s.stamp_ns, s.leader_q, s.leader_qd, s.follower_q, s.follower_qd,
                   previous.leader_wrench, previous.follower_wrench)
            for previous, s in zip(samples[:-2], samples[2:], strict=True)]
    aligned = LoadEstimator(*arms(), EstimatorSettings(wrench_delay_steps=2,
                                                       estimate_bias=False))
    naive = LoadEstimator(*arms(), EstimatorSettings(estimate_bias=False))
    for sample in late:
        aligned.add(sample)
        naive.add(sample)
    # the reading stamped t_k carries the wrench of t_{k-2}: stated, it is exact again
    assert_allclose(aligned.estimate().parameters, parameters, rtol=1e-8, atol=1e-9)
    error = np.linalg.norm(naive.estimate().parameters - parameters)
    assert error > 1e-4 * np.linalg.norm(parameters)


def test_a_static_pose_is_ill_conditioned_and_says_what_is_missing():
    samples, _ = synthetic_samples(600, still=True)
    estimator = LoadEstimator(*arms(), EstimatorSettings(estimate_bias=False))
    for sample in samples:
        estimator.add(sample)
    estimate = estimator.estimate()
    assert estimate.status == ILL_CONDITIONED
    assert estimate.condition_number > 1e4
    assert 'does not identify' in estimate.message and 'I' in estimate.message


def test_gaps_restart_the_window_and_freeze_holds_the_estimate():
    samples, parameters = synthetic_samples(400)
    estimator = LoadEstimator(*arms(), EstimatorSettings(estimate_bias=False))
    for sample in samples[:200] + samples[210:]:
        estimator.add(sample)
    assert estimator.gaps == 1
    assert estimator.samples == 390 - 2 * 4
    assert_allclose(estimator.estimate().parameters, parameters, rtol=1e-8, atol=1e-9)
    estimator.freeze()
    held = estimator.estimate()
    assert held.status == FROZEN
    assert not estimator.add(samples[0])
    estimator.reset()
    assert estimator.samples == 0 and not estimator.frozen


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match='forgetting'):
        EstimatorSettings(forgetting=0.0)
    with pytest.raises(ValueError, match='leader_noise_sigma'):
        EstimatorSettings(leader_noise_sigma=(0.0,) * 6)
