"""The load's model of Section 2 (after Atkeson, An & Hollerbach): L, W_i and the wrench.

The layout of the 10 inertial parameters L of Eq. 19 and the parallel-axis theorem of
Eq. 16 (shared with the simulator's ground truth), the regressor of Eq. 19, the combined
wrench of Eqs. 7-8 (the paper's signs mapped once, here) and its noise, and Eq. 22.

L = [m, m cx, m cy, m cz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz], with c the centre of mass and I the
inertia about the origin of the frame in which L is expressed (the paper's I'_2 order:
I11 I12 I13 I22 I23 I33).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Matrix3 = NDArray[np.float64]

_UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def inertia_about_origin(mass: float, com: Vector, inertia_com: Matrix3) -> Matrix3:
    """Eq. 16: I_2 = I_c + m [(r^T r) E - r r^T], the inertia about a point r from the CoM."""
    com = np.asarray(com, dtype=float)
    return np.asarray(inertia_com, dtype=float) + mass * (com @ com * np.eye(3)
                                                          - np.outer(com, com))


def parameter_vector(mass: float, com: Vector, inertia_com: Matrix3) -> Vector:
    """Return L of Eq. 19 (10,) from mass [kg], CoM [m] and inertia about the CoM [kg m^2]."""
    inertia = inertia_about_origin(mass, com, inertia_com)
    return np.concatenate([[mass], mass * np.asarray(com, dtype=float),
                           [inertia[i, j] for i, j in _UPPER]])


def split_parameter_vector(parameters: Vector) -> tuple[float, Vector, Matrix3]:
    """Return mass, CoM and inertia about the CoM from L (inverse of parameter_vector).

    Eq. 16 read backwards: I_c = I_2 - m [(r^T r) E - r r^T]; needs m > 0.
    """
    mass = float(parameters[0])
    if not mass > 0:
        raise ValueError(f'mass must be > 0 to split L, got {mass}')
    com = np.asarray(parameters[1:4], dtype=float) / mass
    inertia = _symmetric(parameters[4:])
    return mass, com, inertia - mass * (com @ com * np.eye(3) - np.outer(com, com))


def skew(vector: Vector) -> Matrix3:
    """Return [v x], the matrix of the cross product v x (.)."""
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def regressor(linear_acceleration: Vector, angular_velocity: Vector,
              angular_acceleration: Vector, gravity: Vector) -> NDArray[np.float64]:
    """Eq. 19: the 6 x 10 W_i with [f; N] = W_i L, in the frame of L (the follower's).

    Newton-Euler of the load about the frame origin o, in its axes, with a the linear
    acceleration of o, w and dw the angular velocity and acceleration, g gravity:

        f = m (a - g) + ([dw x] + [w x][w x]) m c                 (Eq. 14)
        N = [(g - a) x] m c + I dw + w x (I w)                    (Eq. 17)

    Corrections to the printed equations: Eq. 9 writes xdot_c where the acceleration xddot_c
    belongs (f = m (xddot_c - g), Newton's law); Eqs. 14, 15 and 17 repeat it as xdot_2 for
    the acceleration of the follower's frame. Eq. 18's matrix is garbled in print; the one
    here is Eqs. 14 and 17 written out, which is also Eq. 19's W_i. Eq. 17's ``dw' I'_2``
    is I w = L(w) I' with L(w) of the paper's text, so I dw + w x I w = (L(dw) + [w x] L(w)) I'.
    [f; N] is the total wrench the arms exert on the load (not counting gravity), at o.
    """
    matrix = np.zeros((6, 10))
    matrix.put(REGRESSOR_NONZEROS, regressor_entries(
        np.asarray(linear_acceleration, dtype=float).tolist(),
        np.asarray(angular_velocity, dtype=float).tolist(),
        np.asarray(angular_acceleration, dtype=float).tolist(),
        np.asarray(gravity, dtype=float).tolist()))
    return matrix


# W_i's entries that are not always zero, as flat indices into the (6, 10) W_i, column by
# column (so that a column-major array takes them in order)
REGRESSOR_NONZEROS = np.array([0, 10, 20, 1, 11, 21, 41, 51, 2, 12, 22, 32, 52,
                               3, 13, 23, 33, 43, 34, 44, 54, 35, 45, 55, 36, 46, 56,
                               37, 47, 57, 38, 48, 58, 39, 49, 59])


def regressor_entries(linear_acceleration: list[float], angular_velocity: list[float],
                      angular_acceleration: list[float], gravity: list[float]) -> list[float]:
    """Return :func:`regressor`'s entries at REGRESSOR_NONZEROS, from 3-lists of floats.

    Eqs. 14 and 17 written out entry by entry, as floats ([w x][w x] = w w^T - |w|^2 E, and
    [w x] L(w) with L(w) = [[x, y, z, 0, 0, 0], [0, x, 0, y, z, 0], [0, 0, x, 0, y, z]],
    I w = L(w) I'): a few dozen float operations per sample. They equal the matrix products
    of those equations, which test_estimation keeps as the reference.
    """
    gx, gy, gz = gravity
    ax, ay, az = linear_acceleration
    ax, ay, az = ax - gx, ay - gy, az - gz                       # a - g
    x, y, z = angular_velocity
    dx, dy, dz = angular_acceleration
    xx, yy, zz, xy, xz, yz = x * x, y * y, z * z, x * y, x * z, y * z
    return [ax, ay, az,                                         # m
            -yy - zz, xy + dz, xz - dy, -az, ay,                # m c
            xy - dz, -xx - zz, yz + dx, az, -ax,
            xz + dy, yz - dx, -xx - yy, -ay, ax,
            dx, xz, -xy,                                        # I about the origin
            dy - xz, dx + yz, xx - yy,
            dz + xy, zz - xx, dx - yz,
            -yz, dy, xy,
            yy - zz, dz - xy, dy + xz,
            yz, -xz, dz]


def acceleration_regressor(acceleration: Vector) -> NDArray[np.float64]:
    """W_i's part linear in the frame's classical acceleration [a; dw] (6,): W at w = g = 0.

    W is affine in [a; dw], so a change of the accelerations alone changes W by this of it.
    """
    matrix = np.zeros((6, 10))
    matrix.put(ACCELERATION_NONZEROS,
               acceleration_entries(np.asarray(acceleration, dtype=float).tolist()))
    return matrix


# its entries that are not always zero, as flat indices into the (6, 10) matrix, column by
# column
ACCELERATION_NONZEROS = np.array([0, 10, 20, 11, 21, 41, 51, 2, 22, 32, 52, 3, 13, 33, 43,
                                  34, 35, 45, 36, 56, 47, 48, 58, 59])


def acceleration_entries(acceleration: list[float]) -> list[float]:
    """Return :func:`acceleration_regressor`'s entries at ACCELERATION_NONZEROS (a 6-list)."""
    ax, ay, az, dx, dy, dz = acceleration
    return [ax, ay, az, dz, -dy, -az, ay, -dz, dx, az, -ax, dy, -dx, -ay, ax,
            dx, dy, dx, dz, dx, dy, dz, dy, dz]


def combined_wrench(leader_reading: Vector, follower_reading: Vector,
                    followerMleader_translation: Vector,
                    followerMleader_rotation: Matrix3) -> Vector:
    """Eqs. 7-8 in this project's signs: the arms' total wrench on the load, follower frame.

    Each sensor reads the wrench the load exerts on its arm (docs/hardware.md), so the
    arms exert the opposite on the load. The leader's, at the leader's sensor, is moved to
    the follower's: rotated into its axes, plus r x f for the moment (r from the follower's
    origin to the leader's). The paper's f = f1 - f2 and N = N1 - N2 - r12 x f1 are this
    sum with its sign conventions: here [f; N] = -(F_c2 + X F_c1).
    """
    return np.array(combined_wrench_values(
        np.asarray(leader_reading, dtype=float),
        np.asarray(follower_reading, dtype=float).tolist(),
        np.asarray(followerMleader_translation, dtype=float).tolist(),
        np.asarray(followerMleader_rotation, dtype=float)))


def combined_wrench_values(leader_reading: Vector, follower_reading: list[float],
                           followerMleader_translation: list[float],
                           followerMleader_rotation: Matrix3) -> list[float]:
    """Return :func:`combined_wrench` as a 6-list; the leader's reading and R as arrays."""
    rx, ry, rz = followerMleader_translation
    # both halves of the leader's reading rotated by one product: columns f1, R n1
    (fx, nx), (fy, ny), (fz, nz) = (followerMleader_rotation @ leader_reading.reshape(2, 3).T
                                    ).tolist()
    f0, f1, f2, n0, n1, n2 = follower_reading
    return [-(fx + f0), -(fy + f1), -(fz + f2), -(nx + ry * fz - rz * fy + n0),
            -(ny + rz * fx - rx * fz + n1), -(nz + rx * fy - ry * fx + n2)]


def wrench_noise_covariance(leader_sigma: Vector, follower_sigma: Vector,
                            followerMleader_translation: Vector,
                            followerMleader_rotation: Matrix) -> Matrix:
    """Return the (6, 6) covariance of :func:`combined_wrench`'s result.

    y = -(w2 + A w1), A = [[R, 0], [[r x] R, R]]: Sigma = S2 + A S1 A^T, S diagonal.
    """
    rotation = np.asarray(followerMleader_rotation, dtype=float)
    mapping = np.zeros((6, 6))
    mapping[:3, :3] = mapping[3:, 3:] = rotation
    mapping[3:, :3] = skew(np.asarray(followerMleader_translation, dtype=float)) @ rotation
    return (np.diag(np.square(follower_sigma))
            + mapping @ np.diag(np.square(leader_sigma)) @ mapping.T)


def centroid_to_leader(r12: Vector, r2: Vector) -> Vector:
    """Eq. 22: r1 = r12 - r2, from the load's centroid to the leader's end effector.

    r12 = x1 - x2 (Eq. 6, from the follower's end effector to the leader's) and r2 from the
    follower's end effector to the centroid (Eq. 11), both in the same axes.
    """
    return np.asarray(r12, dtype=float) - np.asarray(r2, dtype=float)


def _symmetric(upper: Vector) -> Matrix3:
    """Return the symmetric 3 x 3 matrix of the entries [xx, xy, xz, yy, yz, zz]."""
    matrix = np.zeros((3, 3))
    for value, (i, j) in zip(upper, _UPPER, strict=True):
        matrix[i, j] = matrix[j, i] = value
    return matrix
