"""The Fourier excitation: at rest where it starts and ends, smooth, its own derivatives.

On the package's stored design (what `trajectory: fourier` runs) and on coefficients made
from the rest conditions' basis: position, velocity and acceleration continuous from rest
(numerically, across t = 0 and the end), the returned velocity and acceleration the time
derivatives of the position, and coefficients that do not start at rest refused.
"""

import numpy as np
from numpy.testing import assert_allclose
import pytest

from dualarm_control.config import ConfigError, resolve
from dualarm_control.excitation.design_file import load_design
from dualarm_control.excitation.optimiser import rest_basis
from dualarm_control.position_control import LEADER_PARAMETERS
from dualarm_control.trajectory import (
    PAPER_Q_I_DEG,
    FourierTrajectory,
    rest_residual,
    trajectory_from_parameters,
)

Q_I = np.deg2rad(PAPER_Q_I_DEG)


def random_fourier(seed: int, harmonics: int = 4, frequency: float = 1.5,
                   periods: int = 2) -> FourierTrajectory:
    rng = np.random.default_rng(seed)
    ab = rng.standard_normal((6, 2 * harmonics - 3)) @ rest_basis(harmonics).T * 0.3
    return FourierTrajectory(Q_I, ab[:, :harmonics], ab[:, harmonics:], frequency,
                             periods / frequency)


@pytest.fixture(scope='module')
def stored():
    return FourierTrajectory.from_design(load_design(), 3.0, Q_I)


def test_the_stored_design_is_a_fourier_path_at_rest_at_t0(stored):
    assert isinstance(stored, FourierTrajectory)
    assert np.shape(stored.sine)[0] == 6 and np.shape(stored.sine)[1] >= 2
    assert rest_residual(stored.sine, stored.cosine, stored.base_frequency) < 1e-9
    assert np.max(np.abs(stored.sample(0.25).q - Q_I)) > 0.05     # it does move


@pytest.mark.parametrize('seed', [None, 0, 1, 2])
def test_position_velocity_and_acceleration_are_continuous_from_rest(request, seed):
    trajectory = (request.getfixturevalue('stored') if seed is None
                  else random_fourier(seed))
    # J bounds the jerk, so a C2 path from rest has |qdd(h)| <= J h, |qd| <= J h^2 / 2 and
    # |q - q0| <= J h^3 / 6 at a distance h from its ends; a jump in the acceleration
    # (a sine not at rest, a bad window) is O(1) there
    omega = 2 * np.pi * trajectory.base_frequency * np.arange(1, trajectory.sine.shape[1] + 1)
    jerk = (np.abs(trajectory.sine) + np.abs(trajectory.cosine)) @ omega ** 3
    for edge in (0.0, 1.0 / trajectory.base_frequency, trajectory.duration):
        for h in (1e-4, 1e-6):
            for side in (-h, h):
                sample = trajectory.sample(edge + side)
                assert np.all(np.abs(sample.q - Q_I) <= jerk * h ** 3 / 6 * 1.001 + 1e-12)
                assert np.all(np.abs(sample.qd) <= jerk * h ** 2 / 2 * 1.001 + 1e-12)
                assert np.all(np.abs(sample.qdd) <= jerk * h * 1.001 + 1e-9)


@pytest.mark.parametrize('seed', [None, 3])
def test_velocity_and_acceleration_are_the_time_derivatives(request, seed):
    trajectory = (request.getfixturevalue('stored') if seed is None
                  else random_fourier(seed))
    h = 1e-5
    for t in np.linspace(0.01, trajectory.duration - 0.01, 17):
        before, now, after = (trajectory.sample(t + d) for d in (-h, 0.0, h))
        assert_allclose((after.q - before.q) / (2 * h), now.qd, atol=1e-5, rtol=1e-6)
        assert_allclose((after.qd - before.qd) / (2 * h), now.qdd, atol=1e-4, rtol=1e-6)


def test_a_series_that_does_not_start_at_rest_or_fit_the_duration_is_refused():
    sine, cosine = np.zeros((6, 3)), np.zeros((6, 3))
    cosine[2, 0] = 0.1                                   # q(0) != q0
    with pytest.raises(ValueError, match='start at rest'):
        FourierTrajectory(Q_I, sine, cosine, 1.0, 1.0)
    sine[1, :2] = [0.2, 0.0]                              # qd(0) != 0
    with pytest.raises(ValueError, match='start at rest'):
        FourierTrajectory(Q_I, sine, np.zeros((6, 3)), 1.0, 1.0)
    with pytest.raises(ValueError, match='whole number'):
        FourierTrajectory(Q_I, np.zeros((6, 3)), np.zeros((6, 3)), 1.0, 1.5)


def test_the_leader_parameters_select_the_stored_design_or_given_coefficients(stored):
    values = resolve(LEADER_PARAMETERS, {'trajectory': 'fourier', 'fourier_duration': 3.0})
    built = trajectory_from_parameters(values)
    for t in (0.1, 0.77, 2.5):
        assert_allclose(built.sample(t).q, stored.sample(t).q, rtol=0, atol=0)
    path = random_fourier(4)
    values = resolve(LEADER_PARAMETERS, {
        'trajectory': 'fourier', 'fourier_sine': path.sine.ravel().tolist(),
        'fourier_cosine': path.cosine.ravel().tolist(),
        'fourier_base_frequency': path.base_frequency, 'fourier_duration': path.duration})
    assert_allclose(trajectory_from_parameters(values).sample(0.3).q, path.sample(0.3).q)
    values['fourier_cosine'] = values['fourier_cosine'][:-1]
    with pytest.raises(ConfigError, match='fourier'):
        trajectory_from_parameters(values)
