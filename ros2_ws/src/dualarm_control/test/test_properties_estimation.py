"""Properties of dualarm_control.estimation (Eqs. 7-8, 16, 19-21) over random bodies and motions.

Each oracle is computed another way than the module does: Newton-Euler about the centre of
mass with np.cross, pinocchio's Force.act for the transport of a wrench, the principal
moments a body was built from for its physical consistency.
"""

from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.estimation.consistency import (
    clip_to_consistent,
    is_physically_consistent,
    project_to_consistent,
    pseudo_inertia,
)
from dualarm_control.estimation.least_squares import RecursiveEstimator, batch_estimate
from dualarm_control.estimation.regressor import (
    combined_wrench,
    parameter_vector,
    regressor,
    split_parameter_vector,
)

PROPERTY = settings(max_examples=60, deadline=None, derandomize=True, database=None)


def floats(bound: float):
    return st.floats(-bound, bound, allow_nan=False, allow_subnormal=False)


def vectors(n: int, bound: float):
    return arrays(np.float64, (n,), elements=floats(bound))


def _exp3(rotation_vector):
    return pin.exp3(rotation_vector)      # a Python function: Hypothesis can describe it


def rotations():
    """Rotation matrices: exp of a rotation vector of up to pi."""
    return vectors(3, np.pi).map(_exp3)


@st.composite
def bodies(draw):
    """(mass [kg], centre of mass [m], inertia about it [kg m^2]) of a rigid body.

    Built from the second moments s_i > 0 of its mass along its principal axes: the
    principal moments s_j + s_k then meet the triangle inequalities strictly.
    """
    mass = draw(st.floats(0.01, 100.0))
    com = draw(vectors(3, 1.0))
    second = mass * draw(arrays(np.float64, (3,), elements=st.floats(1e-4, 1.0)))
    moments = second.sum() - second
    rotation = draw(rotations())
    return mass, com, rotation @ np.diag(moments) @ rotation.T


@PROPERTY
@given(body=bodies(), a=vectors(3, 20.0), w=vectors(3, 10.0), dw=vectors(3, 50.0),
       g=vectors(3, 10.0))
def test_regressor_times_l_is_the_newton_euler_wrench_at_the_frame_origin(body, a, w, dw, g):
    mass, com, inertia_com = body
    wrench = regressor(a, w, dw, g) @ parameter_vector(mass, com, inertia_com)
    # Newton-Euler about the centre of mass, moved to the frame origin
    a_com = a + np.cross(dw, com) + np.cross(w, np.cross(w, com))
    force = mass * (a_com - g)
    moment = inertia_com @ dw + np.cross(w, inertia_com @ w) + np.cross(com, force)
    size = (mass * (20 + 10 + 50 + 100) * 4 + np.abs(inertia_com).max() * 150)
    assert_allclose(wrench, np.concatenate([force, moment]), rtol=0, atol=1e-12 * size)


@PROPERTY
@given(body=bodies())
def test_parameter_vector_and_its_split_are_inverse(body):
    mass, com, inertia_com = body
    parameters = parameter_vector(mass, com, inertia_com)
    assert parameters.shape == (10,)
    back_mass, back_com, back_inertia = split_parameter_vector(parameters)
    assert back_mass == pytest.approx(mass, rel=1e-15)
    assert_allclose(back_com, com, rtol=1e-12, atol=1e-14)
    assert_allclose(back_inertia, inertia_com, rtol=0, atol=1e-12 * mass)


@PROPERTY
@given(mass=st.floats(1e-3, 1e3), rest=vectors(9, 1e3))
def test_split_then_parameter_vector_gives_back_any_l_with_positive_mass(mass, rest):
    parameters = np.concatenate([[mass], rest])
    assert_allclose(parameter_vector(*split_parameter_vector(parameters)), parameters,
                    rtol=1e-9, atol=1e-9 * (1 + np.abs(rest).max() ** 2 / mass))


@PROPERTY
@given(mass=st.floats(max_value=0.0) | st.just(float('nan')), rest=vectors(9, 10.0))
def test_split_refuses_a_mass_that_is_not_positive(mass, rest):
    with pytest.raises(ValueError, match='mass'):
        split_parameter_vector(np.concatenate([[mass], rest]))


@PROPERTY
@given(mass=floats(10.0), com=vectors(3, 1.0),
       moments=arrays(np.float64, (3,), elements=st.floats(-1.0, 2.0)), rotation=rotations())
def test_pseudo_inertia_is_positive_definite_iff_the_body_is_physical(mass, com, moments,
                                                                      rotation):
    # a rigid body: m > 0 and principal moments with J_i + J_j > J_k for every ordering
    triangle = float(min(moments.sum() - 2 * moments))
    # clear of the boundary at the scale of the pseudo-inertia's entries (m |c|^2, I)
    size = np.abs(moments).max() + abs(mass) * (1 + com @ com)
    assume(abs(mass) > 1e-3 and abs(triangle) > 1e-6 * size)
    physical = mass > 0 and triangle > 0
    parameters = parameter_vector(mass, com, rotation @ np.diag(moments) @ rotation.T)
    assert is_physically_consistent(parameters) == physical
    assert (np.linalg.eigvalsh(pseudo_inertia(parameters))[0] > 0) == physical


@PROPERTY
@given(first=vectors(10, 100.0), second=vectors(10, 100.0), alpha=floats(10.0),
       beta=floats(10.0))
def test_pseudo_inertia_is_linear_in_l(first, second, alpha, beta):
    combined = pseudo_inertia(alpha * first + beta * second)
    assert_allclose(combined, alpha * pseudo_inertia(first) + beta * pseudo_inertia(second),
                    rtol=0, atol=1e-11 * 100 * 20)


@PROPERTY
@given(leader=vectors(6, 200.0), follower=vectors(6, 200.0), rotation=rotations(),
       translation=vectors(3, 2.0))
def test_combined_wrench_is_minus_both_readings_moved_to_the_follower(leader, follower,
                                                                     rotation, translation):
    followerMleader = pin.SE3(rotation, translation)
    moved = followerMleader.act(pin.Force(leader[:3], leader[3:])).vector
    assert_allclose(combined_wrench(leader, follower, translation, rotation),
                    -(moved + follower), rtol=0, atol=1e-10 * 200 * 4)


@PROPERTY
@given(readings=arrays(np.float64, (4, 6), elements=floats(200.0)), alpha=floats(10.0),
       beta=floats(10.0), rotation=rotations(), translation=vectors(3, 2.0))
def test_combined_wrench_is_linear_in_the_readings(readings, alpha, beta, rotation,
                                                   translation):
    l1, f1, l2, f2 = readings

    def combined(leader, follower):
        return combined_wrench(leader, follower, translation, rotation)

    assert_allclose(combined(alpha * l1 + beta * l2, alpha * f1 + beta * f2),
                    alpha * combined(l1, f1) + beta * combined(l2, f2),
                    rtol=0, atol=1e-10 * 200 * 20 * 4)


@st.composite
def motions(draw, samples: int):
    """``samples`` random (a, w, dw, g) stacked as regressors (samples, 6, 10).

    Entries are 0 or at least 1e-3 in size (no 1e-200 products that round to a W of zeros).
    """
    entry = st.just(0.0) | st.floats(1e-3, 10.0) | st.floats(-10.0, -1e-3)
    rows = draw(arrays(np.float64, (samples, 12), elements=entry))
    return np.stack([regressor(r[:3], r[3:6], r[6:9], r[9:]) for r in rows])


@PROPERTY
@given(body=bodies(), regressors=motions(8))
def test_batch_estimate_recovers_l_exactly_from_noiseless_samples(body, regressors):
    parameters = parameter_vector(*body)
    wrenches = regressors @ parameters
    estimate = batch_estimate(regressors, wrenches)
    size = 1.0 + np.abs(wrenches).max()
    # least squares on consistent data leaves no residual, identifiable or not ...
    assert_allclose(regressors @ estimate.parameters, wrenches, rtol=0, atol=1e-8 * size)
    assert np.all(estimate.residual_rms <= 1e-8 * size)
    # ... and gives back L itself when the samples identify all ten parameters
    if estimate.identifiable:
        assert_allclose(estimate.parameters, parameters, rtol=0,
                        atol=1e-9 * estimate.condition_number * (1 + np.abs(parameters).max()))


@settings(PROPERTY, max_examples=30)
@given(body=bodies(), regressors=motions(12), forgetting=st.floats(0.9, 1.0),
       noise=arrays(np.float64, (12, 6), elements=floats(1.0)))
def test_recursive_estimator_is_weighted_least_squares_with_its_prior(body, regressors,
                                                                     forgetting, noise):
    # after n samples RLS minimises sum_i lambda^(n-i) |F_i - W_i L|^2 + lambda^n / P0 |L|^2
    wrenches = regressors @ parameter_vector(*body) + noise
    estimator = RecursiveEstimator(forgetting=forgetting, initial_covariance=1e3)
    for w, f in zip(regressors, wrenches, strict=True):
        estimator.update(w, f)
    n = len(regressors)
    weights = forgetting ** np.arange(n - 1, -1, -1)
    normal = forgetting ** n / 1e3 * np.eye(10) + np.einsum(
        'i,iab,iac->bc', weights, regressors, regressors)
    right = np.einsum('i,iab,ia->b', weights, regressors, wrenches)
    expected = np.linalg.solve(normal, right)
    assert estimator.samples == n
    assert_allclose(estimator.parameters, expected, rtol=0,
                    atol=1e-9 * np.linalg.cond(normal) * (1 + np.abs(expected).max()))


@PROPERTY
@given(forgetting=st.floats(max_value=0.0) | st.floats(min_value=1.0, exclude_min=True)
       | st.just(float('nan')))
def test_recursive_estimator_refuses_a_forgetting_factor_outside_0_1(forgetting):
    with pytest.raises(ValueError, match='forgetting'):
        RecursiveEstimator(forgetting=forgetting)


@PROPERTY
@given(mass=st.floats(0.01, 100.0), com=vectors(3, 2.0), inertia=vectors(6, 4.0))
def test_clip_to_consistent_gives_a_rigid_body_with_the_same_mass_and_first_moment(
        mass, com, inertia):
    # any L with m > 0, its centre of mass within 2 m and its inertia entries m * [-4, 4]
    # [m^2]: farther, a clip to the floor (m 1e-12 kg m^2) rounds to singular, which
    # project_to_consistent refuses with ValueError, as documented
    parameters = np.concatenate([[mass], mass * com, mass * inertia])
    clipped = clip_to_consistent(parameters)
    assert is_physically_consistent(clipped)
    assert clipped[0] == mass
    assert_allclose(clipped[1:4], mass * com, rtol=1e-12, atol=1e-15)


@PROPERTY
@given(body=bodies())
def test_clip_and_projection_leave_a_rigid_body_as_it_is(body):
    parameters = parameter_vector(*body)
    assert_allclose(clip_to_consistent(parameters), parameters, rtol=0,
                    atol=1e-12 * (1 + np.abs(parameters).max()))
    projected, distance = project_to_consistent(parameters, np.eye(10))
    assert distance == 0.0 and np.array_equal(projected, parameters)


@settings(PROPERTY, max_examples=20)
@given(body=bodies(), push=vectors(6, 2.0),
       factor=arrays(np.float64, (10, 10), elements=floats(1.0)))
# a move of 1e-5 standard deviations: an absolute stop on d^2 / 2 (1e-9) ended the barrier
# at its first centring, 10 % farther than the clip
@example(body=(0.015625, np.zeros(3), 3.125e-06 * np.eye(3)), push=np.ones(6),
         factor=np.zeros((10, 10)))
def test_projection_is_consistent_and_no_farther_than_the_clip(body, push, factor):
    parameters = parameter_vector(*body)
    parameters[4:] += push * np.abs(parameters[4:]).max()      # the inertia spoilt
    assume(not is_physically_consistent(parameters))
    covariance = factor @ factor.T + 0.1 * np.eye(10)
    projected, distance = project_to_consistent(parameters, covariance)
    assert is_physically_consistent(projected)
    # the clip is one consistent L; the projection is the nearest in the covariance's metric
    move = clip_to_consistent(parameters) - parameters
    clip_distance = float(np.sqrt(move @ np.linalg.solve(covariance, move)))
    assert 0 < distance <= clip_distance * (1 + 1e-6) + 1e-9
    move = projected - parameters
    assert distance == pytest.approx(np.sqrt(move @ np.linalg.solve(covariance, move)),
                                     rel=1e-6)
