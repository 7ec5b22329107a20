"""Properties of dualarm_control.compensation (Section 3, Eqs. 23-46) over random inputs.

The follower's capacity (the scale of a wrench it can add within its limits), Eq. 26's
damped inverse, Eq. 42's split of B1', the overload detector's hysteresis, and the
settings each law refuses.
"""

from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
import numpy as np
from numpy.testing import assert_allclose
import pytest

from dualarm_control.compensation import (
    ForceCompensation,
    OverloadDetector,
    SaturationCompensation,
    compensating_torque,
    damped_transpose_inverse,
    follower_capacity,
    follower_wrench_from_torque,
    split_torque,
)

PROPERTY = settings(max_examples=60, deadline=None, derandomize=True, database=None)


def floats(bound: float):
    return st.floats(-bound, bound, allow_nan=False, allow_subnormal=False)


def vectors(n: int, bound: float):
    return arrays(np.float64, (n,), elements=floats(bound))


@st.composite
def followers(draw):
    """(bias [N m], J^T (n, 6), limit [N m], margin): a follower, its bias anywhere."""
    n = draw(st.integers(5, 7))
    limit = draw(arrays(np.float64, (n,), elements=st.floats(1.0, 300.0)))
    margin = draw(st.floats(0.1, 1.0))
    bias = margin * limit * draw(arrays(np.float64, (n,), elements=st.floats(-1.5, 1.5)))
    jacobian_t = draw(arrays(np.float64, (n, 6), elements=floats(1.0)))
    return bias, jacobian_t, limit, margin


@PROPERTY
@given(follower=followers(), wrench=vectors(6, 500.0))
def test_capacity_is_the_largest_scale_within_the_bound(follower, wrench):
    bias, jacobian_t, limit, margin = follower
    bound = margin * limit
    scale = follower_capacity(bias, jacobian_t, limit, margin)(wrench)
    assert 0.0 <= scale <= 1.0
    torque = bias + scale * (jacobian_t @ wrench)
    tolerance = 1e-9 * (1 + np.abs(bias).max() + np.abs(jacobian_t @ wrench).max())
    if np.all(np.abs(bias) <= bound):
        # the scaled wrench keeps every joint within the bound ...
        assert np.all(np.abs(torque) <= bound + tolerance)
        # ... and is not scaled more than it must: some joint sits on the bound
        if scale < 1.0:
            assert np.max(np.abs(torque) - bound) >= -tolerance
    else:
        # a joint already past the bound: nothing that pushes it further
        pushed = (np.abs(bias) > bound) & (np.sign(bias) * (jacobian_t @ wrench) > 1e-12)
        if np.any(pushed):
            assert scale == 0.0


@PROPERTY
@given(data=st.data(), n=st.integers(5, 7), damping=st.floats(1e-3, 1.0))
def test_damped_inverse_is_the_damped_least_squares_solution(data, n, damping):
    jacobian = data.draw(arrays(np.float64, (6, n), elements=floats(1.0)))
    torque = data.draw(vectors(n, 100.0))
    wrench = damped_transpose_inverse(jacobian, torque, damping)
    assert wrench.shape == (6,)
    # the minimiser of |J^T x - dT1|^2 + lambda^2 |x|^2: its gradient vanishes
    gradient = jacobian @ (jacobian.T @ wrench - torque) + damping ** 2 * wrench
    assert_allclose(gradient, np.zeros(6), rtol=0, atol=1e-9 * (1 + np.abs(torque).max()))
    # bounded near a singularity: sigma / (sigma^2 + lambda^2) <= 1 / (2 lambda)
    assert np.linalg.norm(wrench) <= np.linalg.norm(torque) / (2 * damping) * (1 + 1e-9)
    assert_allclose(follower_wrench_from_torque(jacobian, torque, damping), -wrench)


@PROPERTY
@given(jacobian=arrays(np.float64, (6, 6), elements=floats(1.0)), torque=vectors(6, 100.0))
def test_undamped_inverse_of_a_well_conditioned_jacobian_is_exact(jacobian, torque):
    condition = np.linalg.cond(jacobian)
    assume(condition < 1e4)
    wrench = damped_transpose_inverse(jacobian, torque, 0.0)
    assert_allclose(jacobian.T @ wrench, torque, rtol=0,
                    atol=1e-10 * condition ** 2 * (1 + np.abs(torque).max()))


def unit_or_none(n: int):
    return st.none() | vectors(n, 1.0).filter(lambda v: np.linalg.norm(v) > 1e-3).map(
        lambda v: v / np.linalg.norm(v))


@PROPERTY
@given(data=st.data(), n=st.integers(5, 7), magnitude=st.floats(0.0, 100.0))
def test_split_rebuilds_b1_prime_and_compensation_works_against_it(data, n, magnitude):
    b1_prime = data.draw(vectors(n, 100.0))
    u = data.draw(unit_or_none(n))
    previous_v = data.draw(unit_or_none(n))
    split = split_torque(b1_prime, u, previous_v)
    along = split.b1 * u if u is not None else np.zeros(n)
    torque = compensating_torque(split, magnitude)
    if split.v is None:
        assert_allclose(along, b1_prime, rtol=0, atol=1e-9)
        assert torque is None
        return
    assert_allclose(along + split.b2 * split.v, b1_prime, rtol=0, atol=1e-9 * 100)
    assert np.linalg.norm(split.v) == pytest.approx(1.0)
    if u is not None:
        assert abs(u @ split.v) < 1e-9
    if previous_v is not None:
        assert split.v @ previous_v >= 0.0
    # Eqs. 43-46: |dT1| as asked, off the direction of motion, against B1'
    assert np.linalg.norm(torque) == pytest.approx(magnitude * (split.b2 != 0))
    if u is not None:
        assert abs(u @ torque) <= 1e-9 * (1 + magnitude)
    assert torque @ b1_prime <= 1e-9 * (1 + magnitude) * 100


@PROPERTY
@given(steps=st.lists(st.tuples(st.booleans(), st.floats(0.0, 3.0)), max_size=80),
       release_fraction=st.floats(0.1, 1.0), release_steps=st.integers(1, 5))
def test_the_detector_releases_only_after_enough_calm_steps(steps, release_fraction,
                                                            release_steps):
    bound = 1.0
    detector = OverloadDetector(bound, release_fraction, release_steps)
    for k, (at_limit, error) in enumerate(steps):
        active = detector.update(np.array([at_limit]), error)
        # on iff the last overload (Eqs. 23-24) came with no run of release_steps calm
        # steps after it
        overloads = [j for j, (limit, e) in enumerate(steps[:k + 1]) if limit or e > bound]
        if not overloads:
            assert not active
            continue
        run = longest = 0
        for _, error_after in steps[overloads[-1] + 1:k + 1]:
            run = run + 1 if error_after < release_fraction * bound else 0
            longest = max(longest, run)
        assert active == (longest < release_steps), (k, steps[:k + 1])


@PROPERTY
@given(bound=floats(1.0) | st.just(float('nan')), kp=floats(1e5), damping=floats(1.0))
def test_force_compensation_refuses_bad_settings_with_value_error(bound, kp, damping):
    valid = bound > 0 and kp >= 0 and damping >= 0
    if valid:
        ForceCompensation(bound, kp, damping)
    else:
        with pytest.raises(ValueError):
            ForceCompensation(bound, kp, damping)


@PROPERTY
@given(bound=floats(1.0), dt=floats(0.01), margin=floats(2.0), excess_rate=floats(200.0),
       error_gain=floats(1e6))
def test_saturation_compensation_refuses_bad_settings_with_value_error(bound, dt, margin,
                                                                       excess_rate,
                                                                       error_gain):
    settings_ = dict(bound=bound, dt=dt, margin=margin, excess_rate=excess_rate,
                     error_gain=error_gain)
    valid = (bound > 0 and dt > 0 and 0 < margin <= 1 and excess_rate >= 0
             and error_gain >= 0 and excess_rate * dt < 1)
    if valid:
        SaturationCompensation(**settings_)
    else:
        with pytest.raises(ValueError):
            SaturationCompensation(**settings_)


@settings(PROPERTY, max_examples=40)
@example(follower=(np.zeros(6), np.eye(6), np.ones(6), 1.0),
         jacobian=np.eye(6), steps=[(np.full(3, 0.01), np.full(6, 5.0))] * 3)
@given(follower=followers().filter(lambda f: np.all(np.abs(f[0]) <= f[3] * f[2])),
       jacobian=arrays(np.float64, (6, 6), elements=floats(1.0)),
       steps=st.lists(st.tuples(vectors(3, 0.01), vectors(6, 20.0)), min_size=1, max_size=5))
def test_saturation_compensation_never_asks_more_than_the_follower_can_give(follower,
                                                                           jacobian, steps):
    bias, jacobian_t, limit, margin = follower
    capacity = follower_capacity(bias, jacobian_t, limit, margin)
    law = SaturationCompensation(bound=1e-4, dt=1e-3)
    for error, required in steps:
        result = law.update(jacobian, error, required, np.full(6, 3.0), capacity)
        # what it asks fits: the whole of it is within the follower's bound
        torque = bias + jacobian_t @ result.follower_wrench
        assert np.all(np.abs(torque) <= margin * limit * (1 + 1e-9) + 1e-9)
        assert_allclose(result.torque_correction, -jacobian.T @ result.follower_wrench)
