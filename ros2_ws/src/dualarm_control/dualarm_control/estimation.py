"""Load estimation, Section 2 of the seed paper (Eqs. 1-22), after Atkeson, An & Hollerbach.

So far: the layout of the 10 inertial parameters L of Eq. 19 and the parallel-axis theorem
of Eq. 16, shared by the simulator's ground truth and the estimators.

L = [m, m cx, m cy, m cz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz], with c the centre of mass and I the
inertia about the origin of the frame in which L is expressed (the paper's I'_2 order:
I11 I12 I13 I22 I23 I33).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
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
    inertia = np.zeros((3, 3))
    for value, (i, j) in zip(parameters[4:], _UPPER, strict=True):
        inertia[i, j] = inertia[j, i] = value
    return mass, com, inertia - mass * (com @ com * np.eye(3) - np.outer(com, com))
