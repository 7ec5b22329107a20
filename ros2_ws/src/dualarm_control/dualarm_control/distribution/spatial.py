"""Wrenches on the load and the grasp: F0 (Eqs. 33-34), W (Eqs. 53-54) and its null space.

Frames and signs (world axes throughout):

- ``F_i = [f_i; n_i]`` (6,) [N, N m]: the wrench arm i exerts ON the load, at its grasp
  point p_i. ``F = [F_1; F_2]`` (12,).
- ``F0`` (6,): the total wrench the two arms must exert on the load, about its centre of
  mass c (Eqs. 33-34); :func:`object_wrench`.
- ``r_i = p_i - c``: from the centre of mass to grasp point i; :func:`grasp_matrix` is the W
  of Eq. 54 with W F = F0.

Every F with W F = F0 is F = W^+ F0 + N z, where W^+ F0 is the minimum-norm split (no
internal wrench) and N (12, 6) spans the null space of W (:func:`internal_wrench_basis`).
:func:`cross`, :func:`about_origin` and :func:`in_frame` move a wrench between points and
frames, :func:`on_load` turns a wrist reading into what the arm exerts on the load: every
frame change of a wrench is one of these.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from dualarm_control.arm_model import STANDARD_GRAVITY
from dualarm_control.distribution.arguments import _array
from dualarm_control.estimation.regressor import regressor
from dualarm_control.lean_linalg import solve

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

# Arm 2's 6x6 block of W must be invertible to parameterise the internal wrench from arm 1.
_MAX_CONDITION = 1e12
# Eq. 54's W with r1 = r2 = 0 (Eq. 53's [E6, E6]): :func:`_grasp_matrix` fills in S1, S2.
_GRASP_IDENTITY = np.hstack([np.eye(6), np.eye(6)])
_GRASP_IDENTITY.flags.writeable = False


def object_wrench(mass: float, inertia_com: ArrayLike, linear_acceleration: ArrayLike,
                  angular_velocity: ArrayLike, angular_acceleration: ArrayLike,
                  gravity: ArrayLike = STANDARD_GRAVITY) -> Vector:
    """Eqs. 33-34: F0 = [m (a_c - g); I_c dw + w x (I_c w)], the arms' total wrench on the load.

    The left side of Eq. 33, about the centre of mass, world axes; the paper's ``+ M G``
    with G = [0, 0, g] is ``- m g`` here with the gravity vector g = [0, 0, -9.81]. So a
    load at rest needs F0 = [-m g; 0], its weight held up. Computed as Eq. 19's regressor
    (:func:`estimation.regressor`) with the frame at the centre of mass, the one home of
    the load's Newton-Euler equations.

    :param mass: [kg] > 0.
    :param inertia_com: (3, 3) inertia about the centre of mass in world axes [kg m^2].
    :param linear_acceleration: (3,) of the centre of mass [m/s^2].
    :param angular_velocity: (3,) [rad/s].
    :param angular_acceleration: (3,) [rad/s^2].
    :param gravity: (3,) [m/s^2].
    :return: F0 (6,) [N, N m].
    """
    mass = float(_array(mass, (), 'mass'))
    if mass <= 0:
        raise ValueError(f'mass must be > 0 kg, got {mass}')
    linear_acceleration = _array(linear_acceleration, (3,), 'linear_acceleration')
    angular_velocity = _array(angular_velocity, (3,), 'angular_velocity')
    angular_acceleration = _array(angular_acceleration, (3,), 'angular_acceleration')
    gravity = _array(gravity, (3,), 'gravity')
    return _object_wrench(mass, _array(inertia_com, (3, 3), 'inertia_com'),
                          linear_acceleration, angular_velocity, angular_acceleration, gravity)


def _object_wrench(mass: float, inertia_com: Matrix, linear_acceleration: Vector,
                   angular_velocity: Vector, angular_acceleration: Vector,
                   gravity: Vector) -> Vector:
    """Return :func:`object_wrench` (Eqs. 33-34) of arguments already checked.

    L is ``parameter_vector(mass, 0, inertia_com)`` written out: with the centre of mass at
    the origin, m c = 0 and Eq. 16 adds m [(0^T 0) E - 0 0^T] = +0 to I_c.
    """
    (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = inertia_com.tolist()
    parameters = np.array([mass, 0.0, 0.0, 0.0, ixx + 0.0, ixy + 0.0, ixz + 0.0, iyy + 0.0,
                           iyz + 0.0, izz + 0.0])
    return regressor(linear_acceleration, angular_velocity, angular_acceleration,
                     gravity) @ parameters


def grasp_matrix(r1: ArrayLike, r2: ArrayLike) -> Matrix:
    """Eq. 54: W = [[E, 0, E, 0], [S1, E, S2, E]] (6 x 12), S_i = [r_i x].

    W [F_1; F_2] = F0 sums the wrenches the arms exert at their grasp points into the total
    about the centre of mass: forces add, and each moment gains r_i x f_i, r_i (3,) [m]
    from the centre of mass to grasp point i in world axes. Eq. 53's W = [E6, E6] is the
    same with r_i = 0: it takes wrenches already referred to the centre of mass (the F_i of
    Eq. 33). ``paper_section4.distribution_matrix`` is this with Eq. 55's S1, S2.
    """
    return _grasp_matrix(_array(r1, (3,), 'r1'), _array(r2, (3,), 'r2'))


def _grasp_matrix(r1: Vector, r2: Vector) -> Matrix:
    """Return :func:`grasp_matrix` (Eq. 54) of (3,) arrays already checked."""
    w = _GRASP_IDENTITY.copy()
    for column, (x, y, z) in ((0, r1.tolist()), (6, r2.tolist())):    # S_i = skew(r_i)
        w[3, column + 1], w[3, column + 2] = -z, y
        w[4, column], w[4, column + 2] = z, -x
        w[5, column], w[5, column + 1] = -y, x
    return w


def internal_wrench_basis(w: ArrayLike) -> Matrix:
    """Return N (12, 6) with W N = 0: F = N z are the internal wrenches (Eq. 53's null space).

    N = [E6; -W_2^-1 W_1] for W = [W_1, W_2]: arm 1 exerts z at its grasp point, arm 2 the
    wrench that cancels it on the load. For Eq. 54's W that is -[z_f; z_n + (r1 - r2) x z_f]
    at grasp point 2, i.e. -z referred to grasp point 1. Needs W_2 invertible.
    """
    return _basis(_array(w, (6, 12), 'w'))


def _known_good(r2: Vector) -> bool:
    """Whether Eq. 54's W_2 with this r_2 is invertible by the bound of :func:`_basis`."""
    x, y, z = r2.tolist()
    return (1.0 + math.sqrt(x * x + y * y + z * z)) ** 2 < _MAX_CONDITION


def _basis(w: Matrix, r2: Vector | None = None) -> Matrix:
    """Return N of :func:`internal_wrench_basis`; refuse a W_2 that is (nearly) singular.

    ``r2``: W is Eq. 54's with this r_2. Then W_2 = [[E, 0], [S2, E]] and its inverse
    [[E, 0], [-S2, E]] both have a 2-norm of at most 1 + |r2|, so cond(W_2) <= (1 + |r2|)^2:
    below _MAX_CONDITION the check needs no singular value decomposition.
    """
    left, right = w[:, :6], w[:, 6:]
    known_good = r2 is not None and _known_good(r2)
    if not known_good and not np.linalg.cond(right) < _MAX_CONDITION:
        raise ValueError('w: its right 6x6 block (arm 2) must be invertible, got condition '
                         f'number {np.linalg.cond(right):.3g}')
    return np.vstack([np.eye(6), -solve(right, left)])


def cross(a: Vector, b: Vector) -> Vector:
    """Return a x b for two (3,) vectors (np.cross costs 10x this on 3-vectors)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def about_origin(wrench: Vector, point: Vector) -> Vector:
    """Return a wrench at ``point`` (world axes) as the same wrench about the world origin."""
    f0, f1, f2, n0, n1, n2 = wrench.tolist()
    p0, p1, p2 = point.tolist()
    return np.array([f0, f1, f2, n0 + (p1 * f2 - p2 * f1), n1 + (p2 * f0 - p0 * f2),
                     n2 + (p0 * f1 - p1 * f0)])


def in_frame(wrench: Vector, worldMframe) -> Vector:
    """Return a wrench about the world origin (world axes) at a frame's origin, in its axes.

    ``worldMframe``: the frame's pinocchio SE3 (what ``worldMframe.actInv`` does to a
    pin.Force).
    """
    rotation_t = worldMframe.rotation.T
    o0, o1, o2 = worldMframe.translation.tolist()
    f0, f1, f2, n0, n1, n2 = wrench.tolist()
    # n - o x f (:func:`cross` written out), the moment about the frame's origin
    moment = np.array([n0 - (o1 * f2 - o2 * f1), n1 - (o2 * f0 - o0 * f2),
                       n2 - (o0 * f1 - o1 * f0)])
    return np.concatenate((rotation_t @ wrench[:3], rotation_t @ moment))


def on_load(worldMsensor: pin.SE3, reading: Vector) -> Vector:
    """Return what an arm exerts on the load, world axes about the world origin [N, N m].

    ``reading`` (6,) is its wrist sensor's: what the load exerts on the arm, at the sensor
    origin in sensor axes (the hardware contract); the arm exerts its opposite.
    """
    reading = np.asarray(reading, dtype=float)
    force = worldMsensor.act(pin.Force(-reading[:3], -reading[3:]))
    return np.concatenate([force.linear, force.angular])
