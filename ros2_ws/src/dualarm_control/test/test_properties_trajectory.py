"""Properties of dualarm_control.trajectory over random trajectories and times.

qd is the time derivative of q and qdd that of qd (central finite differences), the motion
stays within its bounds (q_i to q_f for Eqs. 47-50, q0 +- amplitude for the excitation),
is at rest outside its span, and invalid shapes or signs are refused with ValueError.
"""

from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
import numpy as np
from numpy.testing import assert_allclose
import pytest

from dualarm_control.trajectory import (
    PROFILES,
    ExcitationTrajectory,
    JointSpline,
    PaperTrajectory,
)

PROPERTY = settings(max_examples=60, deadline=None, derandomize=True, database=None)
H = 1e-6                     # [s] the finite-difference step
# per unit of time step: the central difference's error is h^2 q''' / 6, here below 1e-7
DERIVATIVE_TOLERANCE = 1e-6


def floats(low: float, high: float):
    return st.floats(low, high, allow_nan=False, allow_subnormal=False)


def vectors(n: int, low: float, high: float):
    return arrays(np.float64, (n,), elements=floats(low, high))


def central_differences(trajectory, t: float):
    """Return (dq/dt, dqd/dt) at t by central differences of step H."""
    before, after = trajectory.sample(t - H), trajectory.sample(t + H)
    return (after.q - before.q) / (2 * H), (after.qd - before.qd) / (2 * H)


@st.composite
def excitations(draw):
    n = draw(st.integers(1, 6))
    duration = draw(floats(0.4, 20.0))
    return ExcitationTrajectory(
        draw(vectors(n, -3.0, 3.0)), draw(vectors(n, -1.0, 1.0)), draw(vectors(n, 0.0, 1.0)),
        draw(vectors(n, -np.pi, np.pi)), duration,
        draw(floats(0.2, duration / 2)))


def _kinks(trajectory: ExcitationTrajectory) -> list[float]:
    """Where the window changes its formula: the ends of the ramps."""
    end, ramp = trajectory.duration, trajectory.ramp
    return [0.0, ramp, end - ramp, end]


@PROPERTY
@given(trajectory=excitations(), fraction=floats(-0.1, 1.1))
def test_excitation_derivatives_are_the_time_derivatives(trajectory, fraction):
    t = fraction * trajectory.duration
    assume(min(abs(t - kink) for kink in _kinks(trajectory)) > 10 * H)
    sample = trajectory.sample(t)
    dq, dqd = central_differences(trajectory, t)
    assert_allclose(sample.qd, dq, rtol=0, atol=DERIVATIVE_TOLERANCE)
    assert_allclose(sample.qdd, dqd, rtol=0, atol=DERIVATIVE_TOLERANCE * 10)


@PROPERTY
@given(trajectory=excitations(), fraction=floats(-0.5, 1.5))
def test_excitation_stays_within_its_amplitude_and_rests_outside_its_span(trajectory,
                                                                          fraction):
    t = fraction * trajectory.duration
    sample = trajectory.sample(t)
    assert np.all(np.abs(sample.q - trajectory.q0) <= np.abs(trajectory.amplitudes) + 1e-12)
    if t <= 0 or t >= trajectory.duration:
        assert np.array_equal(sample.q, trajectory.q0)
        assert not np.any(sample.qd) and not np.any(sample.qdd)


@PROPERTY
@given(trajectory=excitations(), kink=st.integers(0, 3))
def test_excitation_position_and_velocity_are_continuous_at_the_ramps(trajectory, kink):
    t = _kinks(trajectory)[kink]
    before, after = trajectory.sample(t - 1e-9), trajectory.sample(t + 1e-9)
    assert_allclose(after.q, before.q, rtol=0, atol=1e-6)
    assert_allclose(after.qd, before.qd, rtol=0, atol=1e-5)


@PROPERTY
@example(trajectory=ExcitationTrajectory([0.0], [1.0], [0.0], [np.pi / 2], 4.0, 1.0), kink=0)
@given(trajectory=excitations(), kink=st.integers(0, 3))
def test_excitation_acceleration_is_continuous_at_the_ramps(trajectory, kink):
    t = _kinks(trajectory)[kink]
    before, after = trajectory.sample(t - 1e-9), trajectory.sample(t + 1e-9)
    assert_allclose(after.qdd, before.qdd, rtol=0, atol=1e-4)


@PROPERTY
@given(n=st.integers(1, 6), duration=floats(-10.0, 10.0), ramp=floats(-10.0, 10.0))
def test_excitation_refuses_a_ramp_that_does_not_fit_the_duration(n, duration, ramp):
    args = (np.zeros(n), np.ones(n), np.ones(n), np.zeros(n), duration, ramp)
    if duration > 0 and 0 < ramp <= duration / 2:
        ExcitationTrajectory(*args)
    else:
        with pytest.raises(ValueError, match='duration'):
            ExcitationTrajectory(*args)


@PROPERTY
@given(n=st.integers(1, 6), name=st.sampled_from(['amplitudes', 'frequencies', 'phases']),
       spoil=st.sampled_from(['length', 'nan']))
def test_excitation_refuses_an_argument_of_the_wrong_length_or_not_finite(n, name, spoil):
    args = {'amplitudes': np.ones(n), 'frequencies': np.ones(n), 'phases': np.zeros(n)}
    args[name] = np.ones(n + 1) if spoil == 'length' else np.full(n, np.nan)
    with pytest.raises(ValueError, match=name):
        ExcitationTrajectory(np.zeros(n), **args)


@st.composite
def paper_trajectories(draw):
    """Eqs. 47-50 with random bounds: moving joints accelerate towards q_f."""
    n = draw(st.integers(1, 6))
    q_i = draw(vectors(n, -3.0, 3.0))
    moving = draw(arrays(np.bool_, (n,)))
    span = draw(vectors(n, 0.1, 2.0)) * draw(arrays(np.float64, (n,),
                                                     elements=st.sampled_from([-1.0, 1.0])))
    qdd = np.where(moving, np.sign(span) * draw(vectors(n, 0.05, 1.0)), 0.0)
    return PaperTrajectory(q_i, q_i + span, qdd, draw(st.sampled_from(PROFILES)))


@PROPERTY
@given(trajectory=paper_trajectories(), t=floats(-1.0, 12.0))
def test_paper_trajectory_stays_between_its_bounds_and_integrates_its_acceleration(
        trajectory, t):
    sample = trajectory.sample(t)
    low = np.minimum(trajectory.q_i, trajectory.q_f)
    high = np.maximum(trajectory.q_i, trajectory.q_f)
    assert np.all((low - 1e-12 <= sample.q) & (sample.q <= high + 1e-12))
    moving = trajectory.qdd != 0
    assert np.array_equal(sample.q[~moving], trajectory.q_i[~moving])
    assert np.all(np.abs(sample.qd) <= np.abs(trajectory.qdd) * max(t, 0.0) + 1e-12)
    assert np.all(np.abs(sample.qdd) <= np.abs(trajectory.qdd))
    printed = trajectory.profile == 'printed'
    span = np.abs(trajectory.q_f - trajectory.q_i)
    rate = np.where(moving, np.abs(trajectory.qdd), 1.0)
    turns = np.where(moving, np.sqrt((2.0 if printed else 1.0) * span / rate), 0.0)
    stops = turns if printed else 2.0 * turns
    stopped = moving & (t >= stops)
    assert_allclose(sample.q[stopped], trajectory.q_f[stopped], rtol=0, atol=1e-12)
    assert not np.any(sample.qd[stopped]) and not np.any(sample.qdd[stopped])
    if not printed:       # decelerating: the velocity shrinks to zero as the bound nears
        assert np.all(np.abs(sample.qd) <= np.sqrt(2.0 * rate * np.abs(
            trajectory.q_f - sample.q)) * (1 + 1e-9) + 1e-9)
    if trajectory.stop_time > 0:
        assert trajectory.stop_time == pytest.approx(stops[moving].min())
    # after t = 0 and away from the stops, qd and qdd are the derivatives of q and qd
    assume(t > 10 * H and min(abs(t - s) for s in np.concatenate([turns, stops])) > 10 * H)
    dq, dqd = central_differences(trajectory, t)
    assert_allclose(sample.qd, dq, rtol=0, atol=DERIVATIVE_TOLERANCE)
    assert_allclose(sample.qdd, dqd, rtol=0, atol=DERIVATIVE_TOLERANCE)


@PROPERTY
@given(trajectory=paper_trajectories(), t=floats(-10.0, -1e-9))
def test_paper_trajectory_is_at_rest_before_it_starts(trajectory, t):
    sample = trajectory.sample(t)
    assert np.array_equal(sample.q, trajectory.q_i)
    assert not np.any(sample.qd)
    assert not np.any(sample.qdd), sample.qdd


@PROPERTY
@given(q_i=vectors(3, -1.0, 1.0), span=vectors(3, 0.1, 1.0), qdd=vectors(3, 0.1, 1.0),
       joint=st.integers(0, 2))
def test_paper_trajectory_refuses_a_joint_accelerating_away_from_its_bound(q_i, span, qdd,
                                                                          joint):
    qdd = qdd.copy()
    qdd[joint] = -qdd[joint]
    with pytest.raises(ValueError, match='towards its bound'):
        PaperTrajectory(q_i, q_i + span, qdd)
    with pytest.raises(ValueError, match='same length'):
        PaperTrajectory(q_i, q_i + span, np.append(qdd, 0.0))


@st.composite
def splines(draw):
    knots = draw(st.integers(2, 6))
    steps = draw(vectors(knots - 1, 0.2, 3.0))
    times = np.concatenate([[draw(floats(-2.0, 2.0))], np.zeros(knots - 1)])
    times[1:] = times[0] + np.cumsum(steps)
    joints = draw(st.integers(1, 6))
    return JointSpline(times, draw(arrays(np.float64, (knots, joints),
                                          elements=floats(-3.0, 3.0))))


@PROPERTY
@given(spline=splines(), fraction=floats(0.0, 1.0))
def test_spline_passes_through_its_knots_with_its_derivatives(spline, fraction):
    for time, position in zip(spline.times, spline.positions, strict=True):
        assert_allclose(spline.sample(time).q, position, rtol=0, atol=1e-12)
    assert not np.any(spline.sample(spline.times[0]).qd)
    assert not np.any(spline.sample(spline.times[-1]).qd)
    t = spline.times[0] + fraction * (spline.times[-1] - spline.times[0])
    assume(min(abs(t - knot) for knot in spline.times) > 10 * H)
    sample = spline.sample(t)
    dq, dqd = central_differences(spline, t)
    assert_allclose(sample.qd, dq, rtol=0, atol=DERIVATIVE_TOLERANCE * 100)
    assert_allclose(sample.qdd, dqd, rtol=0, atol=DERIVATIVE_TOLERANCE * 100)


@PROPERTY
@given(spline=splines())
def test_spline_velocity_and_acceleration_are_continuous_at_inner_knots(spline):
    for knot in spline.times[1:-1]:
        before, after = spline.sample(knot - 1e-10), spline.sample(knot + 1e-10)
        assert_allclose(after.qd, before.qd, rtol=0, atol=1e-6)
        assert_allclose(after.qdd, before.qdd, rtol=0, atol=1e-6)


def sample_on_arrays(trajectory: PaperTrajectory, t: float):
    """Return PaperTrajectory.sample(t) for t >= 0 as it was computed on whole arrays."""
    qdd, turn = trajectory.qdd, trajectory._turn
    accelerating = t < turn
    q = np.where(accelerating, trajectory.q_i + 0.5 * qdd * t * t, trajectory.q_f)
    qd = np.where(accelerating, qdd * t, 0.0)
    acceleration = np.where(accelerating, qdd, 0.0)
    if trajectory.profile == 'decelerate':
        left = trajectory._arrive - t
        braking = ~accelerating & (left > 0.0)
        q = np.where(braking, trajectory.q_f - 0.5 * qdd * left * left, q)
        qd = np.where(braking, qdd * left, qd)
        acceleration = np.where(braking, -qdd, acceleration)
    moving = qdd != 0.0
    return (np.where(moving, q, trajectory.q_i), np.where(moving, qd, 0.0),
            np.where(moving, acceleration, 0.0))


@pytest.mark.parametrize('profile', PROFILES)
def test_paper_sample_joint_by_joint_is_the_array_computation_to_the_bit(profile):
    """PaperTrajectory.sample in floats: the bits of the array formulas, every phase."""
    trajectory = PaperTrajectory(qdd=(0.2, 0.0, 0.3, 0.0, -0.2, -0.25), profile=profile)
    for t in [*np.linspace(0.0, 1.2 * trajectory.end_time, 997), *trajectory._turn,
              *trajectory._arrive, float('inf')]:
        sample = trajectory.sample(t)
        for value, expected in zip((sample.q, sample.qd, sample.qdd),
                                   sample_on_arrays(trajectory, float(t)), strict=True):
            assert value.dtype == expected.dtype and value.tobytes() == expected.tobytes()
