"""Physical consistency of L: the pseudo-inertia, and the projection onto consistent L."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dualarm_control.estimation.regressor import (
    _symmetric,
    parameter_vector,
    split_parameter_vector,
)
from dualarm_control.lean_linalg import cholesky, eigh, eigvalsh, inv, solve

Vector = NDArray[np.float64]


def pseudo_inertia(parameters: Vector) -> NDArray[np.float64]:
    """Return the 4 x 4 pseudo-inertia [[S, h], [h^T, m]], S = tr(I)/2 E - I, h = m c.

    L is physically consistent (a rigid body can have it) iff this is positive definite
    (Wensing, Kim & Slotine 2017): positive mass, and an inertia about the centre of mass
    that is positive definite and obeys the triangle inequalities. Linear in L.
    """
    inertia = _symmetric(parameters[4:])
    matrix = np.zeros((4, 4))
    matrix[:3, :3] = 0.5 * inertia.trace() * np.eye(3) - inertia
    matrix[:3, 3] = matrix[3, :3] = parameters[1:4]
    matrix[3, 3] = parameters[0]
    return matrix


# J of each unit vector of L: J(L) = sum_k L_k J(e_k) (linear)
_UNIT_PSEUDO_INERTIAS = np.stack([pseudo_inertia(unit) for unit in np.eye(10)])
BOUNDARY_MARGIN = 1e-11    # a projection's least eigenvalue of J, relative to its largest


def is_physically_consistent(parameters: Vector, tolerance: float = 0.0) -> bool:
    """Return whether L describes a rigid body (pseudo-inertia positive definite)."""
    return bool(eigvalsh(pseudo_inertia(np.asarray(parameters, float)))[0]
                > tolerance)


def clip_to_consistent(parameters: Vector, floor: float = 1e-6) -> Vector:
    """Return L with its second moment about the CoM made positive definite; m and c kept.

    A rigid body's Sigma_c = tr(I_c)/2 E - I_c (its mass distribution's second moment about
    the centre of mass, the pseudo-inertia's Schur complement) is positive semi-definite;
    its eigenvalues below ``floor`` times the largest (times m (1 mm)^2 when none is
    positive) are raised to that, and I_c = tr(Sigma_c) E - Sigma_c rebuilt; floor 0 gives
    the semi-definite clip. This is the nearest consistent L with m and c held, in the
    Frobenius norm of Sigma_c: not in the estimate's own metric
    (:func:`project_to_consistent`), of which it is the start. Raises ValueError for m <= 0.
    """
    mass, com, inertia = split_parameter_vector(np.asarray(parameters, dtype=float))
    eigenvalues, axes = eigh(0.5 * np.trace(inertia) * np.eye(3) - inertia)
    lowest = floor * max(float(eigenvalues[-1]), mass * 1e-6)
    second_moment = (axes * np.maximum(eigenvalues, lowest)) @ axes.T
    return parameter_vector(mass, com, np.trace(second_moment) * np.eye(3) - second_moment)


def project_to_consistent(parameters: Vector, covariance: NDArray[np.float64],
                          tolerance: float = 1e-9,
                          guess: Vector | None = None) -> tuple[Vector, float]:
    """Return the consistent L nearest to ``parameters`` in ``covariance``'s metric, and d.

    Minimises d^2 = (L - L^)^T C^-1 (L - L^), the squared Mahalanobis distance of the move,
    over the L whose pseudo-inertia J(L) is positive definite. J is linear in L, so the set
    is a convex cone and the minimum is unique: it is found by a log-barrier interior-point
    method, Newton's method with backtracking on d^2 / 2 - mu log det J(L) from
    :func:`clip_to_consistent`'s start, mu divided by 10 after each centring until 4 mu
    (the barrier's bound on the excess of d^2 / 2) is below ``tolerance`` times the start's
    d^2 / 2 (a relative bound), or once J's smallest eigenvalue is below 1e-10 of its
    largest (the next centring would bring it towards the round-off of
    :func:`is_physically_consistent`). Each new centring starts from the central path's
    tangent (dz/dmu = H^-1 tr(J^-1 dJ/dz), halved until J stays positive definite).
    Newton's method is affine invariant, so the entries' different units and scales do not
    matter; the result is strictly consistent. A consistent L is returned unchanged with
    d = 0.

    With a ``guess`` (the projection of a nearby estimate: the previous one of a stream),
    the optimality conditions on the boundary are solved from it instead
    (:func:`_boundary_projection`, a few Newton steps); if they do not converge to a certified
    optimum, the barrier method runs as without a guess.

    :param covariance: (10, 10) positive definite, of ``parameters``.
    :param guess: a consistent L (10,) near the answer, or None.
    :return: the projected L (10,) and the Mahalanobis distance d of the move [1].
    :raises ValueError: for m <= 0 or a covariance that is not positive definite.
    """
    estimate = np.asarray(parameters, dtype=float)
    if is_physically_consistent(estimate):
        return estimate.copy(), 0.0
    covariance = np.asarray(covariance, dtype=float)
    scale = np.sqrt(np.diag(covariance))
    if not (np.all(np.isfinite(covariance)) and np.all(scale > 0)):
        raise ValueError('the covariance needs finite entries and positive variances')
    eigenvalues, eigenvectors = eigh(covariance / np.outer(scale, scale))
    if not eigenvalues[0] > 1e-12 * eigenvalues[-1]:
        raise ValueError('the covariance is not positive definite')
    # z = (L - L^) / scale: d^2 = z^T metric z, J(z) = origin + sum_k z_k basis_k. With J's
    # Cholesky factor F and C_k = F^-1 basis_k F^-T (symmetric): the barrier's gradient term
    # tr(J^-1 basis_k) = tr(C_k), its Hessian tr(J^-1 basis_i J^-1 basis_j) = <C_i, C_j>,
    # and log det J = 2 sum log diag F, from the factor the line search made.
    metric = (eigenvectors / eigenvalues) @ eigenvectors.T
    basis = _UNIT_PSEUDO_INERTIAS * scale[:, None, None]
    flat, origin = basis.reshape(10, 16), pseudo_inertia(estimate).reshape(16)
    if guess is not None and np.all(np.isfinite(guess)):
        z = _boundary_projection(metric, basis, origin,
                                 (np.asarray(guess, dtype=float) - estimate) / scale)
        nearest = None if z is None else estimate + scale * z
        if nearest is not None and is_physically_consistent(nearest):
            return nearest, float(np.sqrt(z @ metric @ z))
    z = (clip_to_consistent(estimate) - estimate) / scale

    def factor(point: Vector) -> NDArray[np.float64] | None:
        try:
            return cholesky((origin + point @ flat).reshape(4, 4))
        except np.linalg.LinAlgError:
            return None

    def barrier(point: Vector, point_factor, mu: float) -> float:
        # (a Cholesky factor's diagonal is > 0)
        return (0.5 * float(point @ metric @ point)
                - 2.0 * mu * math.fsum(map(math.log, point_factor.diagonal().tolist())))

    current = factor(z)
    if current is None or not np.isfinite(barrier(z, current, 1.0)):
        raise ValueError('no strictly consistent start (the clipped L rounds to singular)')
    start = 0.5 * float(z @ metric @ z)
    threshold = tolerance * start
    mu = max(start, threshold)
    while True:
        value = barrier(z, current, mu)
        for _ in range(50):                                     # centring by Newton
            inverse = inv(current)
            scaled = inverse @ basis @ inverse.T                # C_k
            rows = scaled.reshape(10, 16)
            traces = scaled.trace(axis1=1, axis2=2)             # tr(J^-1 dJ/dz_k)
            gradient = metric @ z - mu * traces
            hessian = metric + mu * (rows @ rows.T)
            step = -solve(hessian, gradient)
            decrement = -float(gradient @ step)
            if decrement < 1e-12:
                break
            t = 1.0
            while t > 1e-12:
                trial = z + t * step
                trial_factor = factor(trial)
                if trial_factor is not None:
                    trial_value = barrier(trial, trial_factor, mu)
                    if trial_value <= value - 0.25 * t * decrement:
                        break
                t *= 0.5
            if t <= 1e-12:
                break
            z, current, value = trial, trial_factor, trial_value
        if 4.0 * mu < threshold:
            break
        margin = eigvalsh((origin + z @ flat).reshape(4, 4))
        if margin[0] < 1e-10 * margin[-1]:       # the next centring would come too close
            break
        # predict the centre of mu / 10 along the path: (metric + mu H) dz = traces dmu
        tangent = solve(hessian, traces) * (-0.9 * mu)
        t = 1.0
        while t > 1e-3:
            predicted = factor(z + t * tangent)
            if predicted is not None:
                z, current = z + t * tangent, predicted
                break
            t *= 0.5
        mu *= 0.1
    return estimate + scale * z, float(np.sqrt(z @ metric @ z))


def _boundary_projection(metric: NDArray[np.float64], basis: NDArray[np.float64],
                         origin: Vector, z: Vector, iterations: int = 12) -> Vector | None:
    """Make the projection's z from a nearby ``z`` by its optimality conditions, or None.

    In project_to_consistent's coordinates (J(z) = origin + sum_k z_k basis_k, the estimate
    at z = 0, outside): the minimum of z^T metric z / 2 over J(z) >= 0 lies on the boundary.
    When J loses one rank there, with null vector v, the conditions are (Lagrange
    multiplier lambda v v^T of the constraint, KKT)

        metric z = lambda g(v),  g_k(v) = v^T basis_k v;   J(z) v = 0;   v^T v = 1,

    15 equations in (z, v, lambda), solved by Newton's method from ``z`` (v: J's eigenvector
    of its least eigenvalue there; lambda: least squares). They certify the global
    minimum of this convex problem when lambda > 0 and J's other three eigenvalues are
    positive; anything else (no convergence, a rank-2 boundary, lambda <= 0) gives None.
    The root lies on the boundary; it is returned moved inwards along z (the direction in
    which J's least eigenvalue grows fastest per unit of distance, lambda g) until that
    eigenvalue is BOUNDARY_MARGIN of the largest, 10^3 times J's round-off and about where
    the barrier method stops (below 1e-10).
    """
    flat = basis.reshape(10, 16)
    z = np.array(z, dtype=float)
    v = eigh((origin + z @ flat).reshape(4, 4))[1][:, 0]
    g = (basis @ v) @ v
    lam = float(g @ (metric @ z)) / float(g @ g)
    jacobian = np.zeros((15, 15))
    jacobian[:10, :10] = metric
    residual = np.empty(15)
    for _ in range(iterations):
        matrix = (origin + z @ flat).reshape(4, 4)
        columns = basis @ v                                   # (10, 4): basis_k v
        g = columns @ v
        moved = metric @ z
        residual[:10] = moved - lam * g
        residual[10:14] = matrix @ v
        residual[14] = 0.5 * (v @ v - 1.0)
        size = max(float(np.abs(moved).max()), 1e-300)
        if (np.abs(residual[:10]).max() <= 1e-13 * size
                and np.abs(residual[10:14]).max() <= 1e-13 * np.abs(matrix).max()
                and abs(residual[14]) <= 1e-14):
            break
        jacobian[:10, 10:14] = -2.0 * lam * columns
        jacobian[:10, 14] = -g
        jacobian[10:14, :10] = columns.T
        jacobian[10:14, 10:14] = matrix
        jacobian[14, 10:14] = v
        try:
            step = solve(jacobian, residual)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(step)):
            return None
        z -= step[:10]
        v -= step[10:14]
        lam -= step[14]
    else:
        return None
    eigenvalues = eigvalsh((origin + z @ flat).reshape(4, 4))
    if not (lam > 0.0 and eigenvalues[1] > 1e-8 * eigenvalues[-1]):
        return None
    # d(least eigenvalue)/dt along z (1 + t) is v^T J(z) v' = g . z = z^T metric z / lambda
    growth = float(z @ metric @ z) / lam
    if not growth > 0.0:
        return None
    return z * (1.0 + (BOUNDARY_MARGIN * eigenvalues[-1] - eigenvalues[0]) / growth)
