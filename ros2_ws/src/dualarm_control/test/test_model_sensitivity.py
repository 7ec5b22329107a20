"""The solution's sensitivity to the differentiation, a model error's std: model_sensitivity."""

from dataclasses import replace

from estimator_samples import arms, synthetic_samples
import numpy as np
from numpy.testing import assert_allclose

from dualarm_control.estimation.differentiation import savitzky_golay_coefficients
from dualarm_control.estimation.estimate import Sample
from dualarm_control.estimation.estimator_settings import EstimatorSettings
from dualarm_control.estimation.model_sensitivity import ModelSensitivity
from dualarm_control.estimation.online_estimator import LoadEstimator
from dualarm_control.estimation.regression_rows import RegressionRows
from dualarm_control.estimation.regressor import regressor


def least_squares(rows):
    stacked = rows.reshape(-1, rows.shape[2])
    return np.linalg.lstsq(stacked[:, :-1], stacked[:, -1], rcond=None)[0]


def test_the_move_is_the_least_squares_solution_s_first_order_change():
    rng = np.random.default_rng(3)
    rows = rng.normal(size=(300, 6, 17))                     # whitened [W y], p = 16
    deltas = np.zeros((300, 6, 16))
    deltas[:, :, :10] = 1e-5 * rng.normal(size=(300, 6, 10))
    sensitivity = ModelSensitivity(16, 1.0)
    for delta, row in zip(deltas, rows, strict=True):
        sensitivity.add(delta[:, :10], row)
    solution = least_squares(rows)
    stacked = rows.reshape(-1, 17)[:, :16]
    inverse = np.linalg.inv(stacked.T @ stacked)
    moved = rows.copy()
    moved[:, :, :16] += deltas
    change = least_squares(moved) - solution
    assert_allclose(sensitivity.move(solution, inverse), change,
                    rtol=1e-4, atol=1e-4 * np.max(np.abs(change)))


def test_a_rebuild_gives_what_the_samples_one_by_one_gave_with_forgetting():
    rng = np.random.default_rng(4)
    rows, deltas = rng.normal(size=(50, 6, 17)), rng.normal(size=(50, 6, 10))
    one_by_one = ModelSensitivity(16, 0.99)
    for delta, row in zip(deltas, rows, strict=True):
        one_by_one.add(delta, row)
    rebuilt = ModelSensitivity(16, 0.99)
    rebuilt.rebuild(deltas, rows, 0.99 ** (0.5 * np.arange(49, -1, -1.0)))
    solution, inverse = rng.normal(size=16), np.eye(16)
    assert_allclose(rebuilt.move(solution, inverse), one_by_one.move(solution, inverse),
                    rtol=1e-12, atol=1e-12)


def test_d_is_w_s_change_with_the_accelerations_of_the_smaller_window():
    leader, follower = arms()
    settings = EstimatorSettings(wrench_delay=0.5e-3)           # tau = half a period
    rows = RegressionRows(leader, follower, settings)
    t = np.arange(rows.window_length) * settings.dt
    fq0 = np.deg2rad([90.0, -74.0, 210.0, 90.0, 90.0, 43.0])
    omega = np.array([9.0, 11.0, 13.0, 17.0, 19.0, 23.0])      # fast: the windows differ
    window = [Sample(int(round(k * 1e6)), fq0, np.zeros(6), fq0 + 0.2 * np.sin(omega * s),
                     0.2 * omega * np.cos(omega * s), np.zeros(6), np.zeros(6))
              for k, s in enumerate(t)]
    _, _, delta = rows.row(window)
    # the same fit's q and qd at the reading's time, the accelerations of both windows
    velocities = np.array([s.follower_qd for s in window[:5]])
    value0 = savitzky_golay_coefficients(2, settings.dt)[0] @ velocities
    value, slope = savitzky_golay_coefficients(2, settings.dt, 0.5e-3)
    smaller = savitzky_golay_coefficients(1, settings.dt, 0.5e-3)[1] @ velocities[1:4]
    fqd = value @ velocities
    fq = window[2].follower_q + 0.25e-3 * (value0 + fqd)
    ws = []
    for fqdd in (slope @ velocities, smaller):
        placement, twist, acceleration = follower.frame_motion(fq, fqd, fqdd,
                                                               follower.sensor_frame)
        ws.append(regressor(acceleration[:3], twist[3:], acceleration[3:],
                            placement.rotation.T @ follower.gravity))
    assert np.max(np.abs(ws[1] - ws[0])) > 1e-4                 # a real difference ...
    assert_allclose(delta, ws[1] - ws[0], rtol=1e-9, atol=1e-12)   # ... and D is it


def test_where_both_windows_are_exact_the_move_is_nothing():
    # cubic joint paths: both fits are exact, the covariance is the noise's alone
    exact, _ = synthetic_samples(600)
    noise = np.random.default_rng(6).normal(size=(600, 6))        # sigma 1, as stated
    samples = [replace(s, follower_wrench=s.follower_wrench + e)
               for s, e in zip(exact, noise, strict=True)]
    estimates = []
    for on in (True, False):
        estimator = LoadEstimator(*arms(), EstimatorSettings(model_sensitivity=on))
        for sample in samples:
            estimator.add(sample)
        estimates.append(estimator.estimate())
    assert_allclose(estimates[0].std, estimates[1].std, rtol=1e-6)
    assert np.all(estimates[0].std > 1e-4)
