"""Load estimation, Section 2 of the seed paper (Eqs. 1-22), after Atkeson, An & Hollerbach.

The layout of the 10 inertial parameters L of Eq. 19 and the parallel-axis theorem of
Eq. 16 (shared with the simulator's ground truth), the regressor of Eq. 19, the combined
wrench of Eqs. 7-8, batch least squares (Eqs. 20-21), Eq. 22, physical consistency and the
projection of an estimate onto the consistent set, the serial-correlation factor of a
covariance, and a recursive estimator.

L = [m, m cx, m cy, m cz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz], with c the centre of mass and I the
inertia about the origin of the frame in which L is expressed (the paper's I'_2 order:
I11 I12 I13 I22 I23 I33).
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix3 = NDArray[np.float64]

_UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
_QR_BLOCK_ROWS = 60_000          # rows of W per Householder QR of batch_estimate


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
    # written out entry by entry ([w x][w x] = w w^T - |w|^2 E, and [w x] L(w) with
    # L(w) = [[x, y, z, 0, 0, 0], [0, x, 0, y, z, 0], [0, 0, x, 0, y, z]], I w = L(w) I'):
    # one array from floats, 4x faster (4.6 against 19.5 us) than the matrix products,
    # which test_estimation keeps as the reference
    gx, gy, gz = np.asarray(gravity, dtype=float).tolist()
    ax, ay, az = np.asarray(linear_acceleration, dtype=float).tolist()
    ax, ay, az = ax - gx, ay - gy, az - gz                       # a - g
    x, y, z = np.asarray(angular_velocity, dtype=float).tolist()
    dx, dy, dz = np.asarray(angular_acceleration, dtype=float).tolist()
    xx, yy, zz, xy, xz, yz = x * x, y * y, z * z, x * y, x * z, y * z
    return np.array([
        [ax, -yy - zz, xy - dz, xz + dy, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [ay, xy + dz, -xx - zz, yz - dx, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [az, xz - dy, yz + dx, -xx - yy, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, az, -ay, dx, dy - xz, dz + xy, -yz, yy - zz, yz],
        [0.0, -az, 0.0, ax, xz, dx + yz, zz - xx, dy, dz - xy, -xz],
        [0.0, ay, -ax, 0.0, -xy, xx - yy, dx - yz, xy, dy + xz, dz]])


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
    rotation = np.asarray(followerMleader_rotation, dtype=float)
    rx, ry, rz = np.asarray(followerMleader_translation, dtype=float).tolist()
    # both halves of the leader's reading rotated by one product: columns f1, R n1
    (fx, nx), (fy, ny), (fz, nz) = (rotation @ np.asarray(leader_reading, dtype=float)
                                    .reshape(2, 3).T).tolist()
    follower = np.asarray(follower_reading, dtype=float)
    return -(np.array([fx, fy, fz, nx + ry * fz - rz * fy, ny + rz * fx - rx * fz,
                       nz + rx * fy - ry * fx]) + follower)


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


def pseudo_inertia(parameters: Vector) -> NDArray[np.float64]:
    """Return the 4 x 4 pseudo-inertia [[S, h], [h^T, m]], S = tr(I)/2 E - I, h = m c.

    L is physically consistent (a rigid body can have it) iff this is positive definite
    (Wensing, Kim & Slotine 2017): positive mass, and an inertia about the centre of mass
    that is positive definite and obeys the triangle inequalities. Linear in L.
    """
    inertia = _symmetric(parameters[4:])
    matrix = np.zeros((4, 4))
    matrix[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    matrix[:3, 3] = matrix[3, :3] = parameters[1:4]
    matrix[3, 3] = parameters[0]
    return matrix


# J of each unit vector of L: J(L) = sum_k L_k J(e_k) (linear)
_UNIT_PSEUDO_INERTIAS = np.stack([pseudo_inertia(unit) for unit in np.eye(10)])
BOUNDARY_MARGIN = 1e-11    # a projection's least eigenvalue of J, relative to its largest


def is_physically_consistent(parameters: Vector, tolerance: float = 0.0) -> bool:
    """Return whether L describes a rigid body (pseudo-inertia positive definite)."""
    return bool(np.linalg.eigvalsh(pseudo_inertia(np.asarray(parameters, float)))[0]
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
    eigenvalues, axes = np.linalg.eigh(0.5 * np.trace(inertia) * np.eye(3) - inertia)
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
    d^2 / 2 (relative: an absolute bound let a move of 1e-5 standard deviations stop at the
    first centring, 10 % farther than the clip; found by the property test), or once J's
    smallest eigenvalue is below 1e-10 of its largest (the next centring would bring it
    towards the round-off of :func:`is_physically_consistent`). Each new centring starts
    from the central path's tangent (dz/dmu = H^-1 tr(J^-1 dJ/dz), halved until J stays
    positive definite): 50 Newton steps instead of 79 for a default run's projections, the
    same point to 3e-10 of a standard deviation. Newton's method is affine
    invariant, so the entries' different units and scales do not matter; the result is
    strictly consistent. A consistent L is returned unchanged with d = 0.

    With a ``guess`` (the projection of a nearby estimate: the previous one of a stream),
    the optimality conditions on the boundary are solved from it instead
    (:func:`_boundary_pieces`, a few Newton steps: ~0.2 against ~2 ms); if they do not
    converge to a certified optimum, the barrier method runs as without a guess.

    :param covariance: (10, 10) positive definite, of ``parameters``.
    :param guess: a consistent L (10,) near the answer, or None.
    :return: the projected L (10,) and the Mahalanobis distance d of the move [1].
    :raises ValueError: for m <= 0 or a covariance that is not positive definite.
    """
    return run_pieces(projection_pieces(parameters, covariance, tolerance, guess))


def run_pieces(pieces: Generator[None, None, object]):
    """Run a generator of pieces of work to its end; return what it returns."""
    while True:
        try:
            next(pieces)
        except StopIteration as done:
            return done.value


def projection_pieces(parameters: Vector, covariance: NDArray[np.float64],
                      tolerance: float = 1e-9, guess: Vector | None = None
                      ) -> Generator[None, None, tuple[Vector, float]]:
    """Make :func:`project_to_consistent` piece by piece: yield between Newton steps.

    A generator that returns (L, d): the same operations in the same order, so the same
    bits, with a yield after the set-up, after each Newton step of the boundary's
    conditions and of the barrier, and after each centring, so that a loop can run one
    piece at a time (EstimationStream(spread=True)); ValueError as project_to_consistent.
    """
    estimate = np.asarray(parameters, dtype=float)
    if is_physically_consistent(estimate):
        return estimate.copy(), 0.0
    covariance = np.asarray(covariance, dtype=float)
    scale = np.sqrt(np.diag(covariance))
    if not (np.all(np.isfinite(covariance)) and np.all(scale > 0)):
        raise ValueError('the covariance needs finite entries and positive variances')
    eigenvalues, eigenvectors = np.linalg.eigh(covariance / np.outer(scale, scale))
    if not eigenvalues[0] > 1e-12 * eigenvalues[-1]:
        raise ValueError('the covariance is not positive definite')
    # z = (L - L^) / scale: d^2 = z^T metric z, J(z) = origin + sum_k z_k basis_k. With J's
    # Cholesky factor F and C_k = F^-1 basis_k F^-T (symmetric): the barrier's gradient term
    # tr(J^-1 basis_k) = tr(C_k), its Hessian tr(J^-1 basis_i J^-1 basis_j) = <C_i, C_j>,
    # and log det J = 2 sum log diag F, from the factor the line search made.
    metric = (eigenvectors / eigenvalues) @ eigenvectors.T
    basis = _UNIT_PSEUDO_INERTIAS * scale[:, None, None]
    flat, origin = basis.reshape(10, 16), pseudo_inertia(estimate).reshape(16)
    yield
    if guess is not None and np.all(np.isfinite(guess)):
        z = yield from _boundary_pieces(metric, basis, origin,
                                        (np.asarray(guess, dtype=float) - estimate) / scale)
        nearest = None if z is None else estimate + scale * z
        if nearest is not None and is_physically_consistent(nearest):
            return nearest, float(np.sqrt(z @ metric @ z))
    z = (clip_to_consistent(estimate) - estimate) / scale

    def factor(point: Vector) -> NDArray[np.float64] | None:
        try:
            return np.linalg.cholesky((origin + point @ flat).reshape(4, 4))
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
            inverse = np.linalg.inv(current)
            scaled = inverse @ basis @ inverse.T                # C_k
            rows = scaled.reshape(10, 16)
            traces = np.trace(scaled, axis1=1, axis2=2)         # tr(J^-1 dJ/dz_k)
            gradient = metric @ z - mu * traces
            hessian = metric + mu * (rows @ rows.T)
            step = -np.linalg.solve(hessian, gradient)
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
            yield
        if 4.0 * mu < threshold:
            break
        margin = np.linalg.eigvalsh((origin + z @ flat).reshape(4, 4))
        if margin[0] < 1e-10 * margin[-1]:       # the next centring would come too close
            break
        # predict the centre of mu / 10 along the path: (metric + mu H) dz = traces dmu
        tangent = np.linalg.solve(hessian, traces) * (-0.9 * mu)
        t = 1.0
        while t > 1e-3:
            predicted = factor(z + t * tangent)
            if predicted is not None:
                z, current = z + t * tangent, predicted
                break
            t *= 0.5
        mu *= 0.1
        yield
    return estimate + scale * z, float(np.sqrt(z @ metric @ z))


def _boundary_pieces(metric: NDArray[np.float64], basis: NDArray[np.float64],
                     origin: Vector, z: Vector,
                     iterations: int = 12) -> Generator[None, None, Vector | None]:
    """Make the projection's z from a nearby ``z`` by its optimality conditions, or None.

    A generator (:func:`run_pieces`) that yields after each Newton step.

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
    the barrier method stops (below 1e-10): on a default run's projections the distance
    then agrees with the barrier's to 3e-8 standard deviations.
    """
    flat = basis.reshape(10, 16)
    z = np.array(z, dtype=float)
    v = np.linalg.eigh((origin + z @ flat).reshape(4, 4))[1][:, 0]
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
            step = np.linalg.solve(jacobian, residual)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(step)):
            return None
        z -= step[:10]
        v -= step[10:14]
        lam -= step[14]
        yield
    else:
        return None
    eigenvalues = np.linalg.eigvalsh((origin + z @ flat).reshape(4, 4))
    if not (lam > 0.0 and eigenvalues[1] > 1e-8 * eigenvalues[-1]):
        return None
    # d(least eigenvalue)/dt along z (1 + t) is v^T J(z) v' = g . z = z^T metric z / lambda
    growth = float(z @ metric @ z) / lam
    if not growth > 0.0:
        return None
    return z * (1.0 + (BOUNDARY_MARGIN * eigenvalues[-1] - eigenvalues[0]) / growth)


def standard_deviations(covariance: NDArray[np.float64]) -> Vector:
    """Return the square roots of a covariance's diagonal (round-off negatives as 0)."""
    return np.sqrt(np.maximum(np.diag(np.asarray(covariance, dtype=float)), 0.0))


def serial_correlation_factor(residuals: NDArray[np.float64], batch: int = 0,
                              min_batches: int = 10) -> float:
    """Return max(1, max_a tau_a), tau_a the integrated autocorrelation time of column a.

    By batch means: over nb = n // B batches of B consecutive samples (the newest nb B),
    tau_a = B mean_b(ebar_ba^2) / mean(e_a^2), ebar_ba the mean of batch b. For white
    residuals tau_a is 1 (it scatters by about sqrt(2 / nb)); for serially correlated ones
    it tends to 1 + 2 sum_k rho_a(k), the factor by which their sum's variance exceeds the
    white one's, less about 2 sum_k k rho_a(k) / B: correlation longer than B is under-
    counted, and tau_a cannot exceed about B. No mean is removed (a mean over the series is
    an error that does not average out). Fewer than ``min_batches`` batches, or a column
    of zeros: 1 for it.

    ``batch`` 0 chooses B from the data: B = floor(sqrt(n)), doubled while the factor
    exceeds B / 3 (the correlation is not short against the batch, so it is under-counted)
    and ``min_batches`` batches of twice the length still fit; the largest factor found.
    White residuals keep sqrt(n); the smooth model error of noise-free data (a
    differentiation's, a discretisation's) goes to the longest batches the series allows.

    :param residuals: (n, k) time series, one column per axis, oldest first.
    :param batch: B [samples]; 0: chosen as above.
    """
    residuals = np.asarray(residuals, dtype=float)
    n = residuals.shape[0]
    if batch > 0:
        return _batch_means_factor(residuals, int(batch), min_batches)
    size = int(np.sqrt(n))
    factor = _batch_means_factor(residuals, size, min_batches)
    while factor > size / 3.0 and n // (2 * size) >= min_batches:
        size *= 2
        factor = max(factor, _batch_means_factor(residuals, size, min_batches))
    return factor


def _batch_means_factor(residuals: NDArray[np.float64], size: int, min_batches: int) -> float:
    """Return max(1, max_a tau_a) by batch means of ``size`` samples (see above)."""
    n = residuals.shape[0]
    count = n // size if size > 0 else 0
    if count < min_batches:
        return 1.0
    series = residuals[n - count * size:]
    # sums by einsum and reduceat (np.mean over axes: 90 against 35 us for 2000 x 6)
    power = np.einsum('ij,ij->j', series, series)                  # n mean(e^2)
    sums = np.add.reduceat(series, np.arange(0, count * size, size), axis=0)  # size ebar_b
    seen = power > 0
    if not np.any(seen):
        return 1.0
    # size mean_b(ebar_b^2) / mean(e^2) = sum_b sums_b^2 / power (the series has count size)
    tau = np.einsum('ij,ij->j', sums, sums)[seen] / power[seen]
    return max(1.0, float(np.max(tau)))


@dataclass(frozen=True)
class BatchEstimate:
    """Eqs. 20-22 and 16 over a batch of samples."""

    parameters: Vector            # L (10,)
    covariance: NDArray[np.float64]   # (10, 10) [squared units of L]
    condition_number: float       # of the column-scaled stacked regressor [1]
    residual_rms: Vector          # (6,) [N, N m]
    samples: int
    identifiable: bool            # condition_number below the threshold
    consistent: bool              # a rigid body can have these parameters

    @property
    def std(self) -> Vector:
        """Return the standard deviation of each parameter."""
        return standard_deviations(self.covariance)


def batch_estimate(regressors: NDArray[np.float64], wrenches: NDArray[np.float64],
                   max_condition: float = 1e4) -> BatchEstimate:
    """Eqs. 20-21: L from n >= 2 samples, by least squares on the stacked W and F_t.

    Solved on the column-scaled system by Householder QR, in blocks of rows (constant extra
    memory), then an SVD of the 10 x 10 factor: never the normal equations (W^T W)^-1 of
    Eq. 21, whose condition is the square of W's. The covariance is s^2 (W^T W)^-1 with s^2
    the residual variance (white, equal noise on every row assumed). Data that cannot
    identify all 10 parameters (one static pose, a pure translation) give a huge or infinite
    condition number and ``identifiable`` False.

    :param regressors: (n, 6, 10) W_i; :param wrenches: (n, 6) [f; N] of each sample.
    """
    w = np.asarray(regressors, dtype=float).reshape(-1, 10)
    y = np.asarray(wrenches, dtype=float).reshape(-1)
    n = w.shape[0] // 6
    # column norms by einsum: np.linalg.norm(w, axis=0) took 0.86 s of 6e6 x 10 (its
    # temporaries), as long as all the QR blocks; this 0.04 s
    scale = np.sqrt(np.einsum('ij,ij->j', w, w))
    scale[scale == 0.0] = 1.0
    factor = np.zeros((0, 11))
    # one buffer [factor; block] filled in place (a new block and its concatenation per QR
    # were a quarter of the time)
    buffer = np.empty((min(_QR_BLOCK_ROWS, w.shape[0]) + 11, 11))
    for start in range(0, w.shape[0], _QR_BLOCK_ROWS):
        rows, kept = min(_QR_BLOCK_ROWS, w.shape[0] - start), factor.shape[0]
        buffer[:kept] = factor
        np.divide(w[start:start + rows], scale, out=buffer[kept:kept + rows, :10])
        buffer[kept:kept + rows, 10] = y[start:start + rows]
        factor = np.linalg.qr(buffer[:kept + rows], mode='r')
    r_ww = np.zeros((10, 10))
    r_wy = np.zeros(10)
    rows = min(factor.shape[0], 10)
    r_ww[:rows], r_wy[:rows] = factor[:rows, :10], factor[:rows, 10]
    u, singular, vt = np.linalg.svd(r_ww)
    full_rank = singular[-1] > 0
    condition = float(singular[0] / singular[-1]) if full_rank else float('inf')
    keep = singular > singular[0] * 1e-12
    solution = vt[keep].T @ ((u[:, keep].T @ r_wy) / singular[keep])
    parameters = solution / scale
    residual = y - w @ parameters
    dof = max(w.shape[0] - 10, 1)
    variance = float(residual @ residual) / dof
    inverse = (vt[keep].T / singular[keep] ** 2) @ vt[keep]
    covariance = variance * inverse / np.outer(scale, scale)
    by_axis = residual.reshape(n, 6)
    rms = np.sqrt(np.einsum('ij,ij->j', by_axis, by_axis) / n)
    return BatchEstimate(parameters, covariance, condition, rms, n,
                         identifiable=condition < max_condition,
                         consistent=is_physically_consistent(parameters))


class RecursiveEstimator:
    """Recursive least squares with exponential forgetting, one 6-D sample at a time.

    Beyond the paper: an estimate per sample. P starts at ``initial_covariance`` E (large:
    no prior), and each sample (W_i, F_i) updates L and P with the gain
    K = P W^T (lambda E + W P W^T)^-1; ``forgetting`` lambda < 1 weights old samples down
    (time constant dt / (1 - lambda)), 1 keeps them all.
    """

    def __init__(self, forgetting: float = 1.0, initial_covariance: float = 1e6) -> None:
        """Start from L = 0 with a wide covariance."""
        if not 0.0 < forgetting <= 1.0:
            raise ValueError(f'forgetting must be in (0, 1], got {forgetting}')
        self.forgetting = forgetting
        self._initial = initial_covariance
        self.reset()

    def reset(self) -> None:
        """Forget everything."""
        self.parameters = np.zeros(10)
        self.covariance = self._initial * np.eye(10)
        self.samples = 0

    def update(self, regressor_i: NDArray[np.float64], wrench: Vector) -> Vector:
        """Take one sample (6 x 10 W_i, 6 wrench); return the new L."""
        w = np.asarray(regressor_i, dtype=float)
        p_wt = self.covariance @ w.T
        gain = np.linalg.solve(self.forgetting * np.eye(6) + w @ p_wt, p_wt.T).T
        self.parameters = self.parameters + gain @ (np.asarray(wrench, float)
                                                    - w @ self.parameters)
        self.covariance = (self.covariance - gain @ w @ self.covariance) / self.forgetting
        self.covariance = 0.5 * (self.covariance + self.covariance.T)
        self.samples += 1
        return self.parameters
