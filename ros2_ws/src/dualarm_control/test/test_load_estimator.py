"""The streaming load estimator: differentiation, kinematics, bias, status, and settings."""

from estimator_samples import COM, DT, INERTIA, MASS, arms, synthetic_samples
import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.config import resolve
from dualarm_control.estimation.differentiation import savitzky_golay_coefficients
from dualarm_control.estimation.estimate import Sample
from dualarm_control.estimation.estimate_status import (
    COLLECTING,
    CONVERGED,
    FROZEN,
    ILL_CONDITIONED,
)
from dualarm_control.estimation.estimator_settings import (
    EstimatorSettings,
    estimator_parameters,
    settings_from_parameters,
)
from dualarm_control.estimation.online_estimator import LoadEstimator
from dualarm_control.estimation.regressor import (
    combined_wrench,
    wrench_noise_covariance,
)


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
    samples, parameters = synthetic_samples(800, bias=bias)
    estimator = LoadEstimator(*arms(), EstimatorSettings(estimate_bias=estimate_bias,
                                                         filter_half_window=3))
    for sample in samples:
        estimator.add(sample)
    estimate = estimator.estimate()
    assert estimate.samples == 800 - 6
    assert_allclose(estimate.parameters, parameters, rtol=1e-9, atol=1e-9)
    assert_allclose(estimate.bias, bias, atol=1e-8)
    assert_allclose(estimate.mass, MASS, rtol=1e-9)
    assert_allclose(estimate.com, COM, atol=1e-9)
    assert_allclose(estimate.inertia, INERTIA, atol=1e-8)
    assert estimate.status == CONVERGED and estimate.consistent
    assert np.all(estimate.residual_rms < 1e-5)     # sums of squares: sqrt(eps) |y| floor
    assert_allclose(estimator.latest_parameters(), parameters, rtol=1e-9, atol=1e-9)


def test_an_estimate_is_not_converged_before_the_drift_check_watched_a_whole_window():
    """The drift check keeps solutions from min_samples on; until it has kept them over
    drift_window it cannot see how a transient moves the solution, so the estimate says
    collecting however small its std (with the check off: converged)."""
    samples, _ = synthetic_samples(600)
    watched, unwatched = (LoadEstimator(*arms(), EstimatorSettings(drift_window=window))
                          for window in (0.5, 0.0))
    for sample in samples:
        watched.add(sample)
        unwatched.add(sample)
    assert unwatched.estimate().status == CONVERGED
    early = watched.estimate()
    assert early.status == COLLECTING and 'drift check' in early.message
    more, _ = synthetic_samples(800)
    for sample in more[600:]:
        watched.add(sample)
    assert watched.estimate().status == CONVERGED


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
    aligned = LoadEstimator(*arms(), EstimatorSettings(wrench_delay=2e-3,
                                                       estimate_bias=False))
    naive = LoadEstimator(*arms(), EstimatorSettings(estimate_bias=False))
    for sample in late:
        aligned.add(sample)
        naive.add(sample)
    # the reading stamped t_k carries the wrench of t_{k-2}: stated, it is exact again
    assert_allclose(aligned.estimate().parameters, parameters, rtol=1e-8, atol=1e-9)
    error = np.linalg.norm(naive.estimate().parameters - parameters)
    assert error > 1e-4 * np.linalg.norm(parameters)


def test_a_reading_a_fraction_of_a_sample_late_is_paired_with_its_motion():
    # the simulator at a 4 ms control period over 1 ms physics: a reading is of the motion
    # one physics step before its stamp, a quarter sample
    samples, parameters = synthetic_samples(300, dt=4e-3, delay=1e-3)
    aligned = LoadEstimator(*arms(), EstimatorSettings(dt=4e-3, wrench_delay=1e-3,
                                                       estimate_bias=False))
    whole = LoadEstimator(*arms(), EstimatorSettings(dt=4e-3, wrench_delay=4e-3,
                                                     estimate_bias=False))
    naive = LoadEstimator(*arms(), EstimatorSettings(dt=4e-3, estimate_bias=False))
    for sample in samples:
        for estimator in (aligned, whole, naive):
            estimator.add(sample)
    # the motion a quarter sample after the centre: exact but for q's trapezoid (tau^3)
    error = {name: np.linalg.norm(e.estimate().parameters - parameters)
             for name, e in (('aligned', aligned), ('whole', whole), ('naive', naive))}
    assert error['aligned'] < 1e-6 * np.linalg.norm(parameters), error
    assert min(error['whole'], error['naive']) > 100 * error['aligned'], error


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
    with pytest.raises(ValueError, match='outlier_gate'):
        EstimatorSettings(outlier_gate=5.0)
    with pytest.raises(ValueError, match='follower_sensor_range'):
        EstimatorSettings(follower_sensor_range=(100.0,) * 5)
    with pytest.raises(ValueError, match='consistency_gate'):
        EstimatorSettings(consistency_gate=-1.0)


def test_the_node_parameters_give_the_settings():
    assert settings_from_parameters(resolve(estimator_parameters(), {})) == EstimatorSettings()
    given = {'consistency_gate': 2.5, 'correlation_window': 500, 'correlation_batch': 20,
             'leader_sensor_range': [300.0] * 3 + [30.0] * 3,
             'follower_sensor_range': [200.0] * 3 + [20.0] * 3, 'outlier_gate': 80.0}
    settings = settings_from_parameters(resolve(estimator_parameters(), given))
    assert (settings.consistency_gate, settings.correlation_window,
            settings.correlation_batch, settings.outlier_gate) == (2.5, 500, 20, 80.0)
    assert settings.leader_sensor_range == (300.0,) * 3 + (30.0,) * 3
    assert settings.follower_sensor_range == (200.0,) * 3 + (20.0,) * 3


