"""An estimate that knows its error: the consistent set, the covariance of correlated
residuals, saturated readings and gross outliers gated, a stream's last estimate."""

from functools import lru_cache

from estimator_samples import (
    COM,
    INERTIA,
    MASS,
    SIGMA,
    ar1,
    arms,
    estimate_of,
    flat_panel,
    noisy_samples,
    sine_motion,
    synthetic_samples,
    to_tuple,
)
import numpy as np
from numpy.testing import assert_allclose

from dualarm_control.arm_description import load_arm
from dualarm_control.estimation.consistency import is_physically_consistent
from dualarm_control.estimation.estimate import Sample, estimate_errors
from dualarm_control.estimation.estimate_status import (
    CONVERGED,
    INCONSISTENT,
)
from dualarm_control.estimation.estimate_stream import EstimationStream
from dualarm_control.estimation.estimator_settings import (
    EstimatorSettings,
)
from dualarm_control.estimation.online_estimator import LoadEstimator
from dualarm_control.trajectory import (
    EXCITATION_AMPLITUDES,
    EXCITATION_FREQUENCIES,
    EXCITATION_PHASES,
    PAPER_Q_I_DEG,
    ExcitationTrajectory,
)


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


def _inputs(sample):
    return (('leader_state', (sample.leader_q, sample.leader_qd)),
            ('follower_state', (sample.follower_q, sample.follower_qd)),
            ('leader_wrench', sample.leader_wrench),
            ('follower_wrench', sample.follower_wrench))


def _fed(samples, late_by: int, stopped_at: int | None = None):
    """Feed the stream with the follower's wrench ``late_by`` samples behind the rest."""
    stream = EstimationStream(LoadEstimator(*arms(), EstimatorSettings(
        leader_noise_sigma=(1e-9,) * 6, follower_noise_sigma=tuple(SIGMA))), 100_000_000)
    returned = []
    for k in range(len(samples) + late_by):
        for index, only in ((k, ('leader_state', 'follower_state', 'leader_wrench')),
                            (k - late_by, ('follower_wrench',))):
            if not 0 <= index < len(samples) or (
                    stopped_at is not None and 'follower_wrench' in only and index >= stopped_at):
                continue
            for name, value in _inputs(samples[index]):
                if name in only:
                    estimate = stream.offer(samples[index].stamp_ns, name, value)
                    if estimate is not None:
                        returned.append(estimate)
    return returned, stream


def test_an_input_that_comes_late_still_pairs_each_sample_with_its_motion():
    # the follower's wrench 300 samples (0.3 s of data) behind the other three, as a reader
    # behind or a repaired datagram makes it: the same samples, the same estimates, to the bit
    motion = sine_motion(701, MASS, tuple(COM), to_tuple(flat_panel()))
    samples = noisy_samples(motion, np.random.default_rng(4).normal(size=(701, 6)) * SIGMA)
    in_order, stream = _fed(samples, 0)
    late, late_stream = _fed(samples, 300)
    assert late_stream.estimator.samples == stream.estimator.samples > 600
    assert len(late) == len(in_order) and [repr(e) for e in late] == [repr(e) for e in in_order]
    # an input that stops: what waits is dropped past the window, the rest goes on
    _, stopped = _fed(samples, 0, stopped_at=200)
    _, first = _fed(samples[:200], 0)
    assert stopped.estimator.samples == first.estimator.samples > 0
    assert len(stopped._inputs) <= EstimationStream.PENDING_WINDOW_NS // 1_000_000 + 1
