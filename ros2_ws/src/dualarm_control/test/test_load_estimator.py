"""The streaming load estimator: differentiation, kinematics, bias, status, and the plant."""

from functools import lru_cache

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.arm_model import load_arm
from dualarm_control.config import resolve
from dualarm_control.estimation.consistency import is_physically_consistent
from dualarm_control.estimation.differentiation import savitzky_golay_coefficients
from dualarm_control.estimation.estimate import Sample, estimate_errors
from dualarm_control.estimation.estimate_status import (
    CONVERGED,
    FROZEN,
    ILL_CONDITIONED,
    INCONSISTENT,
)
from dualarm_control.estimation.estimate_stream import EstimationStream
from dualarm_control.estimation.estimator_settings import (
    EstimatorSettings,
    estimator_parameters,
    settings_from_parameters,
)
from dualarm_control.estimation.online_estimator import LoadEstimator
from dualarm_control.estimation.regressor import (
    combined_wrench,
    parameter_vector,
    regressor,
    skew,
    wrench_noise_covariance,
)
from dualarm_control.trajectory import (
    EXCITATION_AMPLITUDES,
    EXCITATION_FREQUENCIES,
    EXCITATION_PHASES,
    PAPER_Q_I_DEG,
    ExcitationTrajectory,
)

DT = 1e-3
FOLLOWER_BASE = pin.SE3(np.eye(3), np.array([0.8, 0.0, 0.3]))
MASS, COM = 3.0, np.array([0.05, -0.1, 0.3])
INERTIA = np.array([[0.05, 0.01, 0.0], [0.01, 0.08, -0.005], [0.0, -0.005, 0.04]])


def arms():
    return load_arm('puma560', 'leader_'), load_arm('puma560', 'follower_',
                                                      base_placement=FOLLOWER_BASE)


def cubic_motion(k, q0, coefficients, dt=DT, delay=0.0):
    """q = q0 + c1 t + c2 t^2 + c3 t^3 per joint at t = k dt - delay: S-G is exact on qd."""
    t = k * dt - delay
    c1, c2, c3 = coefficients
    return q0 + c1 * t + c2 * t * t + c3 * t ** 3, c1 + 2 * c2 * t + 3 * c3 * t * t, \
        2 * c2 + 6 * c3 * t


def synthetic_samples(n, *, bias=None, seed=0, still=False, dt=DT, delay=0.0):
    """Samples whose wrenches are Eq. 19 exactly for the follower's motion (plus ``bias``
    on the combined wrench), split between the sensors with a random internal wrench.

    Sample k is stamped k ``dt``; its readings are of the motion ``delay`` [s] earlier.
    """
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
        fq, fqd, fqdd = cubic_motion(k, fq0, f_coefficients, dt, delay)
        lq, lqd, _ = cubic_motion(k, lq0, l_coefficients, dt, delay)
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
        if delay:        # the joints at the stamp itself
            fq, fqd, _ = cubic_motion(k, fq0, f_coefficients, dt)
            lq, lqd, _ = cubic_motion(k, lq0, l_coefficients, dt)
        samples.append(Sample(int(round(k * dt * 1e9)), lq, lqd, fq, fqd, w1, w2))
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


# --- longer runs: a sinusoidal motion with sensor noise, and the simulated cell ----------
SIGMA = np.array([0.05] * 3 + [0.002] * 3)          # [N, N m], a real F/T sensor at 1 kHz
FREQUENCIES = 2 * np.pi * np.array([0.3, 0.45, 0.6, 0.75, 0.9, 1.1])     # [rad/s]
AMPLITUDES = np.array([0.3, 0.3, 0.4, 0.8, 0.8, 0.8])                    # [rad]


@lru_cache(maxsize=4)
def sine_motion(count, mass, com, inertia):
    """The follower's samples (q, qd) and the exact combined wrench, a sine per joint.

    The leader holds still (X changes with the follower). The wrench is Eq. 19's for the
    analytic acceleration; the estimator's Savitzky-Golay error on these sines is below
    1e-4 N, far under the noise.
    """
    leader, follower = arms()
    parameters = parameter_vector(mass, np.array(com), np.array(inertia))
    fq0 = np.deg2rad([90.0, -74.0, 210.0, 90.0, 90.0, 43.0])
    lq = np.deg2rad([-90.0, -90.0, 0.0, 0.0, 90.0, 90.0])
    leader_placement = leader.placement(lq, leader.sensor_frame)
    rows = []
    for k in range(count):
        phase = FREQUENCIES * k * DT
        fq = fq0 + AMPLITUDES * np.sin(phase)
        fqd = AMPLITUDES * FREQUENCIES * np.cos(phase)
        fqdd = -AMPLITUDES * FREQUENCIES ** 2 * np.sin(phase)
        placement, twist, acceleration = follower.frame_motion(fq, fqd, fqdd,
                                                               follower.sensor_frame)
        y = regressor(acceleration[:3], twist[3:], acceleration[3:],
                      placement.rotation.T @ follower.gravity) @ parameters
        rows.append((k * 1_000_000, fq, fqd, y, placement.actInv(leader_placement)))
    return lq, tuple(rows), parameters


def noisy_samples(motion, noise):
    """Return samples whose combined wrench is the motion's plus ``noise`` (n, 6).

    The leader's sensor reads it all, the follower's 0.
    """
    lq, rows, _ = motion
    samples = []
    for (stamp, fq, fqd, y, followerMleader), error in zip(rows, noise, strict=True):
        measured = y + error
        rotation, r = followerMleader.rotation, followerMleader.translation
        f1 = -rotation.T @ measured[:3]
        n1 = rotation.T @ (-measured[3:] - skew(r) @ (rotation @ f1))
        samples.append(Sample(stamp, lq, np.zeros(6), fq, fqd, np.concatenate([f1, n1]),
                              np.zeros(6)))
    return samples


def estimate_of(samples, **settings):
    """Run an estimator over ``samples``: combined wrench noise SIGMA in the follower's axes.

    (S2 = SIGMA^2 and S1 about 0 in Sigma = S2 + A S1 A^T.)
    """
    estimator = LoadEstimator(*arms(), EstimatorSettings(
        leader_noise_sigma=(1e-9,) * 6, follower_noise_sigma=tuple(SIGMA), **settings))
    for sample in samples:
        estimator.add(sample)
    return estimator.estimate()


def ar1(rng, count, rho):
    """Return (count, 6) AR(1) noise of standard deviation SIGMA, correlation rho^lag."""
    series = np.empty((count, 6))
    series[0] = rng.normal(size=6)
    drive = rng.normal(size=(count, 6)) * np.sqrt(1.0 - rho * rho)
    for k in range(1, count):
        series[k] = rho * series[k - 1] + drive[k]
    return series * SIGMA


def flat_panel():
    """A 0.4 m x 0.3 m panel of 3 kg, tilted: Izz = Ixx + Iyy in its axes (Sigma_c singular)."""
    rotation = pin.utils.rotate('z', 0.5) @ pin.utils.rotate('x', 0.3)
    sigma = rotation @ np.diag([3.0 * 0.4 ** 2 / 12, 3.0 * 0.3 ** 2 / 12, 0.0]) @ rotation.T
    return np.trace(sigma) * np.eye(3) - sigma


def to_tuple(matrix):
    return tuple(map(tuple, matrix))


def test_a_flat_panel_is_projected_onto_the_consistent_set_and_converges():
    motion = sine_motion(3000, MASS, tuple(COM), to_tuple(flat_panel()))
    truth = motion[2]
    assert is_physically_consistent(truth)                 # on the boundary, just inside
    samples = noisy_samples(motion, np.random.default_rng(0).normal(size=(3000, 6)) * SIGMA)
    estimate = estimate_of(samples)
    # the least-squares L crosses the boundary (any noise can): no rigid body has it ...
    assert not is_physically_consistent(estimate.raw_parameters)
    # ... but the nearest one that has lies well within its covariance: reported, converged
    assert estimate.status == CONVERGED and estimate.projected and estimate.consistent
    assert is_physically_consistent(estimate.parameters)
    assert 0.0 < estimate.projection_distance <= 3.0
    assert 'projected' in estimate.message and f'{estimate.projection_distance:.3g}' in \
        estimate.message
    # projecting onto a convex set that holds the truth brings the estimate nearer to it
    inverse = np.linalg.inv(estimate.covariance)
    raw_error, error = estimate.raw_parameters - truth, estimate.parameters - truth
    assert error @ inverse @ error < raw_error @ inverse @ raw_error
    assert np.linalg.norm(estimate.inertia - flat_panel()) < 2e-5         # [kg m^2]
    # with no move allowed, the same data are inconsistent as before
    strict = estimate_of(samples, consistency_gate=0.0)
    assert strict.status == INCONSISTENT and not strict.projected and not strict.consistent
    assert_allclose(strict.parameters, estimate.raw_parameters, rtol=0, atol=0)


def stream_estimates(samples):
    """Feed ``samples`` to an EstimationStream (0.1 s) input by input: [(index, estimate)]."""
    stream = EstimationStream(LoadEstimator(*arms(), EstimatorSettings(
        leader_noise_sigma=(1e-9,) * 6, follower_noise_sigma=tuple(SIGMA))), 100_000_000)
    returned = []
    for k, sample in enumerate(samples):
        for name, value in (('leader_state', (sample.leader_q, sample.leader_qd)),
                            ('follower_state', (sample.follower_q, sample.follower_qd)),
                            ('leader_wrench', sample.leader_wrench),
                            ('follower_wrench', sample.follower_wrench)):
            estimate = stream.offer(sample.stamp_ns, name, value)
            if estimate is not None:
                returned.append((k, estimate))
    return returned, stream


def test_closing_a_stream_estimates_again_only_when_samples_came_after_the_last():
    motion = sine_motion(701, MASS, tuple(COM), to_tuple(flat_panel()))
    samples = noisy_samples(motion, np.random.default_rng(3).normal(size=(701, 6)) * SIGMA)
    # the last sample (0.7 s) is due: its estimate was returned, close() gives nothing more
    # (estimating again would project again from another guess: other bits)
    returned, stream = stream_estimates(samples)
    assert returned[-1][0] == len(samples) - 1
    assert stream.close() == [] and stream.close() == []
    assert returned[-1][1].samples == stream.estimator.samples
    # five samples after the due one: one more estimate, of all of them, once
    returned, stream = stream_estimates(samples[:696])
    tail = stream.close()
    assert [e.samples for e in tail] == [stream.estimator.samples]
    assert tail[-1].samples > returned[-1][1].samples
    assert stream.close() == []


def test_an_estimate_far_from_any_rigid_body_stays_inconsistent():
    sigma = np.diag([0.04, 0.0225, -0.005])                 # a negative second moment
    motion = sine_motion(1500, MASS, tuple(COM), to_tuple(np.trace(sigma) * np.eye(3) - sigma))
    samples = noisy_samples(motion, np.random.default_rng(1).normal(size=(1500, 6)) * SIGMA)
    estimate = estimate_of(samples)
    assert estimate.status == INCONSISTENT and not estimate.consistent
    assert not estimate.projected and estimate.projection_distance > 3.0
    assert_allclose(estimate.parameters, estimate.raw_parameters, rtol=0, atol=0)
    assert 'standard deviations away' in estimate.message


def test_the_covariance_is_inflated_for_serially_correlated_residuals():
    motion = sine_motion(3000, MASS, tuple(COM), to_tuple(INERTIA))
    truth = motion[2]
    white = estimate_of(noisy_samples(
        motion, np.random.default_rng(0).normal(size=(3000, 6)) * SIGMA))
    assert 1.0 <= white.covariance_inflation < 1.6     # the largest of 6 estimates of 1
    assert white.rejected_outliers == 0                 # and no good sample is an outlier
    correlated = [estimate_of(noisy_samples(motion, ar1(np.random.default_rng(seed), 3000,
                                                        0.9)))
                  for seed in (0, 1)]
    reported, uninflated = [], []
    for estimate in correlated:
        # AR(1), rho 0.9: tau = 19 (less the batch means' bias)
        assert 10.0 < estimate.covariance_inflation < 25.0
        assert estimate.rejected_outliers == 0
        z = (estimate.parameters - truth) / estimate.std
        assert abs(z[0]) < 3.0                          # std(m) covers the mass's error
        reported.extend(z)
        uninflated.extend(z * np.sqrt(estimate.covariance_inflation))
    # over the 10 parameters of both runs the errors are about one reported standard
    # deviation; the white-noise covariance would have claimed them 4.4 times smaller
    assert 0.5 < np.sqrt(np.mean(np.square(reported))) < 1.6
    assert np.sqrt(np.mean(np.square(uninflated))) > 3.0


def test_saturated_readings_are_skipped_and_counted():
    samples, parameters = synthetic_samples(400)
    broken = list(samples)
    for k in (250, 260, 270):                            # a sensor at its range
        s = broken[k]
        broken[k] = Sample(s.stamp_ns, s.leader_q, s.leader_qd, s.follower_q, s.follower_qd,
                           s.leader_wrench, np.array([0.0, 0.0, -1000.0, 0.0, 0.0, 0.0]))
    s = broken[280]                                      # a reading lost: NaN
    broken[280] = Sample(s.stamp_ns, s.leader_q, s.leader_qd, s.follower_q, s.follower_qd,
                         np.full(6, np.nan), s.follower_wrench)
    ranged = LoadEstimator(*arms(), EstimatorSettings(
        estimate_bias=False, follower_sensor_range=(1000.0,) * 3 + (100.0,) * 3))
    unranged = LoadEstimator(*arms(), EstimatorSettings(estimate_bias=False,
                                                        outlier_gate=float('inf')))
    for sample in broken:
        ranged.add(sample)
        unranged.add(sample)
    estimate = ranged.estimate()
    assert estimate.rejected_saturated == 4 and estimate.rejected_outliers == 0
    assert estimate.samples == 400 - 4 - 4          # the window of 5, the 4 skipped
    assert_allclose(estimate.parameters, parameters, rtol=1e-8, atol=1e-9)
    assert '4 saturated readings' in estimate.message
    # unranged, the NaN is still refused but the 1000 N readings wreck the exact fit
    assert unranged.estimate().rejected_saturated == 1
    assert np.linalg.norm(unranged.estimate().parameters - parameters) > 1e-2


@lru_cache(maxsize=1)
def cell_run():
    """3 s of the default cell's excitation with real sensor noise: samples and truth."""
    from dualarm_sim.closed_loop import run_closed_loop
    from dualarm_sim.plant import DualArmPlant, PlantConfig
    from dualarm_sim.sensors import SensorSpec

    noise = tuple(SIGMA)
    config = PlantConfig(leader_sensor=SensorSpec(noise_sigma=noise),
                         follower_sensor=SensorSpec(noise_sigma=noise), seed=0)
    trajectory = ExcitationTrajectory(np.deg2rad(PAPER_Q_I_DEG), EXCITATION_AMPLITUDES,
                                      EXCITATION_FREQUENCIES, EXCITATION_PHASES, 3.0, 0.75)
    samples = []

    def take(state):
        leader, follower = state.arms['leader'], state.arms['follower']
        samples.append(Sample(int(round(state.time * 1e9)), leader.q, leader.qd, follower.q,
                              follower.qd, leader.wrench, follower.wrench))

    run_closed_loop(config, trajectory, 3.0, take)
    return config, tuple(samples), DualArmPlant(config).true_load_parameters('follower')[:3]


def cell_estimator(config, **settings):
    return LoadEstimator(
        load_arm(config.leader_arm, 'leader_', base_placement=config.leader_base,
                 gravity=config.gravity),
        load_arm(config.follower_arm, 'follower_', base_placement=config.follower_base,
                 gravity=config.gravity),
        EstimatorSettings(dt=config.dt, wrench_delay=config.dt / 2,
                          leader_noise_sigma=tuple(SIGMA),
                          follower_noise_sigma=tuple(SIGMA), **settings))


def test_gross_outliers_are_gated_out_of_a_cell_run():
    config, samples, truth = cell_run()
    rng = np.random.default_rng(7)
    spiked = list(samples)
    hits = rng.choice(np.arange(100, len(samples) - 10), size=len(samples) // 100,
                      replace=False)                     # 1 %, some before min_samples
    for k in hits:
        s = spiked[k]
        readings = s.leader_wrench.copy(), s.follower_wrench.copy()
        readings[rng.integers(2)][rng.integers(3)] += rng.choice([-200.0, 200.0])    # [N]
        spiked[k] = Sample(s.stamp_ns, s.leader_q, s.leader_qd, s.follower_q, s.follower_qd,
                           *readings)
    runs = {}
    for name, data, settings in (('clean', samples, {}), ('spiked', spiked, {}),
                                 ('ungated', spiked, {'outlier_gate': float('inf')})):
        estimator = cell_estimator(config, **settings)
        for k, sample in enumerate(data):
            estimator.add(sample)
            if name == 'spiked' and k % 100 == 0:
                estimator.estimate()             # publishing does not change the result
        runs[name] = estimator.estimate()
    errors = {name: estimate_errors(e.mass, e.com, e.inertia, *truth)
              for name, e in runs.items()}
    targets = {'mass_rel': 0.005, 'com_mm': 2.0, 'inertia_rel': 0.05}    # the bench's
    for name in ('clean', 'spiked'):
        assert runs[name].status == CONVERGED
        assert all(errors[name][key] < limit for key, limit in targets.items()), errors
    # every spike is counted (the clean run skips a few start-up samples as well)
    assert runs['spiked'].rejected_outliers - runs['clean'].rejected_outliers == len(hits)
    assert f'{runs["spiked"].rejected_outliers} outliers' in runs['spiked'].message
    assert_allclose(runs['spiked'].parameters, runs['clean'].parameters,
                    atol=float(np.max(3 * runs['clean'].std)))
    # without the gate the same spikes drive the estimate out of the targets
    assert runs['ungated'].rejected_outliers == 0
    assert any(errors['ungated'][key] > limit for key, limit in targets.items()), errors
    # the estimates in between changed nothing: live and offline stay identical
    again = cell_estimator(config)
    for sample in spiked:
        again.add(sample)
    repeated = again.estimate()
    assert np.array_equal(repeated.parameters, runs['spiked'].parameters)
    assert np.array_equal(repeated.covariance, runs['spiked'].covariance)
    assert repeated.rejected_outliers == runs['spiked'].rejected_outliers
