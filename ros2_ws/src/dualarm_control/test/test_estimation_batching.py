"""The estimator's per-sample shortcuts give the bits of the plain computations they replace.

RegressionRows.block (its own pinocchio Data, entries written by struct into a column-major
block), the folds of SquareRootInformation (rows written into the next QR's place) and the
batched products of ModelSensitivity each against the straightforward version.
"""

from estimator_samples import arms, synthetic_samples
import numpy as np
from numpy.testing import assert_array_equal
import pytest

from dualarm_control.estimation.estimator_settings import EstimatorSettings
from dualarm_control.estimation.model_sensitivity import BATCH, ModelSensitivity
from dualarm_control.estimation.regression_rows import RegressionRows, _packing
from dualarm_control.estimation.regressor import (
    acceleration_regressor,
    combined_wrench,
    regressor,
)
from dualarm_control.estimation.square_root_information import QR_BATCH, SquareRootInformation


def _reference_rows(rows, leader, follower, samples):
    """[W E y] and D as the estimator made them sample by sample, through ArmModel."""
    h = rows.settings.filter_half_window
    value, slope = rows._coefficients                  # noqa: SLF001 - the same fit
    fqd_window = np.array([s.follower_qd for s in samples[:2 * h + 1]])
    fqd, fqdd = value @ fqd_window, slope @ fqd_window
    centre, measured = samples[h], samples[h + rows.delay_samples]
    placement, twist, acceleration = follower.frame_motion(centre.follower_q, fqd, fqdd,
                                                           follower.sensor_frame)
    followerMleader = placement.actInv(leader.placement(centre.leader_q, leader.sensor_frame))
    augmented = np.zeros((6, rows.unknowns + 1))
    augmented[:, :10] = regressor(acceleration[:3], twist[3:], acceleration[3:],
                                  placement.rotation.T @ follower.gravity)
    if rows.settings.estimate_bias:
        augmented[:, 10:16] = np.eye(6)
    augmented[:, -1] = combined_wrench(measured.leader_wrench, measured.follower_wrench,
                                       followerMleader.translation, followerMleader.rotation)
    change = rows._alternative_slope @ fqd_window - fqdd    # noqa: SLF001
    delta = acceleration_regressor(follower.frame_acceleration(
        centre.follower_q, np.zeros(6), change, follower.sensor_frame, 'local'))
    return augmented, followerMleader, delta


@pytest.mark.parametrize('estimate_bias', [True, False])
def test_the_block_holds_the_rows_of_the_kinematics_and_eq_19_to_the_bit(estimate_bias):
    leader, follower = arms()
    rows = RegressionRows(leader, follower, EstimatorSettings(estimate_bias=estimate_bias))
    samples, _ = synthetic_samples(40, seed=4)
    for start in range(0, 40 - rows.window_length, 7):
        window = samples[start:start + rows.window_length]
        augmented, followerMleader, delta = rows.row(window)
        expected, expected_x, expected_delta = _reference_rows(rows, leader, follower, window)
        assert_array_equal(augmented, expected)
        assert augmented.tobytes() == np.ascontiguousarray(expected).tobytes()   # signed zeros
        assert_array_equal(delta, expected_delta)
        assert_array_equal(followerMleader.homogeneous, expected_x.homogeneous)


def test_the_block_has_no_d_without_the_alternative_differentiation():
    rows = RegressionRows(*arms(), EstimatorSettings(model_sensitivity=False))
    samples, _ = synthetic_samples(rows.window_length)
    augmented, _, delta = rows.row(samples)
    assert delta is None and rows.width == augmented.shape[1] == 17


def test_packing_writes_doubles_in_place_and_zeros_between():
    target = np.full(7, np.nan)
    _packing(np.array([1, 2, 5]), 7).pack_into(target, 0, 1.5, -2.0, 3.0)
    assert_array_equal(target, [0.0, 1.5, -2.0, 0.0, 0.0, 3.0, 0.0])
    with pytest.raises(ValueError, match='increase'):
        _packing(np.array([2, 1]), 7)


def _reference_factor(samples, forgetting):
    """R folded QR_BATCH samples at a time by concatenation, as the factor was kept."""
    factor = np.zeros((0, samples.shape[2]))
    for start in range(0, len(samples), QR_BATCH):
        batch = samples[start:start + QR_BATCH]
        count = len(batch)
        weights = np.repeat(forgetting ** (0.5 * np.arange(count - 1, -1, -1.0)), 6)
        factor = np.linalg.qr(np.concatenate([forgetting ** (0.5 * count) * factor,
                                              batch.reshape(count * 6, -1)
                                              * weights[:, None]]), mode='r')
    return factor


@pytest.mark.parametrize('forgetting', [1.0, 0.99])
def test_r_is_the_qr_of_the_rows_folded_in_batches_to_the_bit(forgetting):
    rng = np.random.default_rng(2)
    samples = rng.normal(size=(3 * QR_BATCH + 3, 6, 17))
    information = SquareRootInformation(17, forgetting)
    for count, sample in enumerate(samples, start=1):
        information.add(sample)
        if count % 5 == 0 or count == len(samples):       # reading R changes nothing
            assert_array_equal(information.r, _reference_factor(samples[:count], forgetting))
    held = information.r
    information.add(samples[0])
    assert_array_equal(held, _reference_factor(samples, forgetting))   # a copy, not a view


@pytest.mark.parametrize('forgetting', [1.0, 0.995])
def test_sensitivity_sums_are_those_of_sample_by_sample_to_the_bit(forgetting):
    rng = np.random.default_rng(3)
    count = 2 * BATCH + 5
    deltas, rows = rng.normal(size=(count, 6, 10)), rng.normal(size=(count, 6, 17))
    sensitivity = ModelSensitivity(16, forgetting)
    expected = np.zeros((16, 17))
    for delta, row in zip(deltas, rows, strict=True):
        sensitivity.add(delta, row)
        expected *= forgetting
        expected[:10] += delta.T @ row
    solution, inverse = rng.normal(size=16), np.eye(16)
    gram = expected[:, :16]
    assert_array_equal(sensitivity.move(solution, inverse),
                       inverse @ (expected[:, 16] - gram @ solution - gram.T @ solution))
