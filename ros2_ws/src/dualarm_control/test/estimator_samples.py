"""Samples for the estimator's tests: exact wrenches of known loads, with and without noise.

Synthetic motions of the default arms (no plant): cubic joint paths, on which
Savitzky-Golay is exact, and sines with sensor noise (white or AR(1)).
"""

from functools import lru_cache

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin

from dualarm_control.arm_description import load_arm
from dualarm_control.estimation.estimate import Sample
from dualarm_control.estimation.estimator_settings import EstimatorSettings
from dualarm_control.estimation.online_estimator import LoadEstimator
from dualarm_control.estimation.regressor import combined_wrench, parameter_vector, regressor, skew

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

