"""Strategy 1: the optimal distribution of a known load (Eqs. 30-34, 53-54).

Once the load is known (estimated by :mod:`dualarm_control.estimation`, Eqs. 1-22), the
paper hands it to an existing known-load method; this is one after Zheng & Luh (1988): the
two arms share the load's wrench so that their weighted joint torques are smallest, within
every joint's torque limit.

Frames and signs (world axes throughout):

- ``F_i = [f_i; n_i]`` (6,) [N, N m]: the wrench arm i exerts ON the load, at its grasp
  point p_i. ``F = [F_1; F_2]`` (12,).
- ``F0`` (6,): the total wrench the two arms must exert on the load, about its centre of
  mass c (Eqs. 33-34); :func:`object_wrench`.
- ``r_i = p_i - c``: from the centre of mass to grasp point i; :func:`grasp_matrix` is the W
  of Eq. 54 with W F = F0.
- ``J_i`` (6, n_i): the Jacobian of grasp point i in world axes at that point, pinocchio's
  LOCAL_WORLD_ALIGNED (``ArmModel.jacobian(q, frame, 'world')``): rows [v; w], so the
  power of F_i through the arm's motion is F_i^T J_i qd and its joint torque J_i^T F_i.

The joint torques, Eqs. 30-32 with the sign written out. Eq. 30 is
D(q) qdd + H(q, qd) qd + G(q) = T + J^T F with F the wrench the environment exerts on the
end effector; its left side is B, the torque the arm alone needs for its motion
(``ArmModel.inverse_dynamics``, armature included). Arm i exerts F_i on the load, so the
load exerts -F_i on arm i (Newton's third law) and

    T_i = B_i - J_i^T (-F_i) = B_i + J_i^T F_i.

The paper prints T_i = B_i - J_i^T F_i (Eqs. 31-32) with the same F_i that Eq. 33 sums into
the load's dynamics (F_1 + F_2 = F0): both cannot hold, and the physics gives the plus.
(``paper_section4`` reproduces the printed sign on purpose.)

The split. Every F with W F = F0 is F = W^+ F0 + N z, where W^+ F0 is the minimum-norm
split (no internal wrench) and N (12, 6) spans the null space of W
(:func:`internal_wrench_basis`): N z is a pair of wrenches that cancel on the load and only
squeeze, stretch or twist it. z (6,) [N, N m] is the internal wrench arm 1 exerts on the
load at grasp point 1; arm 2 exerts -z, referred to grasp point 1. :func:`distribute`
minimises the weighted torque norm

    sum_i || D_i T_i ||^2,   D_i = diag(weights_i)  (default 1 / limit_i: load ratios)

over z subject to |T_ij| <= limit_ij, a quadratic program in the six entries of z: first
the unconstrained weighted least-squares solution in closed form; when it meets every limit
it is also the constrained optimum, otherwise ``quadprog`` (Goldfarb-Idnani dual active set)
solves the QP. When no z meets every limit, the limits are relaxed by a slack s >= 0
(|T| <= limit + s) and VIOLATION_WEIGHT * sum (D s)^2 + cost is minimised: the solution
approaches the least weighted squared violation, with the cost breaking ties, and the
result says ``feasible=False``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
import quadprog

from dualarm_control.arm_model import STANDARD_GRAVITY, ArmKinematics, ArmModel
from dualarm_control.estimation import parameter_vector, regressor, skew

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Solver = Literal['auto', 'quadprog']

# Weight of the squared weighted limit violation against the cost, when no split meets
# every limit (both are in the units of D T squared).
VIOLATION_WEIGHT = 1e6
# Arm 2's 6x6 block of W must be invertible to parameterise the internal wrench from arm 1.
_MAX_CONDITION = 1e12
# Smallest eigenvalue of the cost's Hessian in z, relative to its largest.
_RIDGE = 1e-10
# A Hessian whose largest eigenvalue is below this moves no torque at all (Jacobians of
# 1e-160 gave 1e-320, a subnormal whose ridge lost every digit: internal wrenches of 1e126
# N that broke the balance of W F = F0); it is ridged as a zero one.
_NEGLIGIBLE = 1e-100
# Eq. 54's W with r1 = r2 = 0 (Eq. 53's [E6, E6]): :func:`_grasp_matrix` fills in S1, S2.
_GRASP_IDENTITY = np.hstack([np.eye(6), np.eye(6)])
_GRASP_IDENTITY.flags.writeable = False
_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False


class ActiveBound(NamedTuple):
    """A torque limit the solution sits on (or beyond): T[arm][joint] = sign * limit."""

    arm: int     # 0 or 1, in the order of ``jacobians``
    joint: int   # index in that arm's joints
    sign: int    # +1 the upper limit, -1 the lower


@dataclass(frozen=True)
class Distribution:
    """The split of F0 between two arms and what it costs their joints.

    ``solver`` is 'closed_form' (the weighted least-squares optimum meets every limit),
    'quadprog' (a limit is active, or the QP was asked for), 'quadprog_slack' (no split
    meets every limit: the least violating one) or 'fixed' (the caller chose the internal
    wrench). ``active_bounds`` is quadprog's active set on the 'quadprog' path (those
    torques sit on their limit up to rounding, so a margin may read -1e-15), and otherwise
    the bounds with margin <= 0 (none for 'closed_form').
    """

    wrenches: Vector              # (2, 6) F_i, arm i on the load at p_i, world [N, N m]
    internal_wrench: Vector       # (6,) z: F = W^+ F0 + N z [N, N m]
    torques: list[Vector]         # T_i = B_i + J_i^T F_i, (n_i,) each [N m]
    margins: list[Vector]         # limit_i - |T_i|, (n_i,) each [N m]; < 0 violated
    min_margin: float             # smallest margin over both arms [N m]
    violations: Vector            # (2,) each arm's worst max(0, |T| - limit) [N m]
    feasible: bool                # every |T_ij| <= limit_ij (by quadprog: up to rounding)
    active_bounds: list[ActiveBound]
    solver: str
    cost: float                   # sum_i ||D_i T_i||^2 [units of D T squared]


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
    """Return :func:`object_wrench` (Eqs. 33-34) of arguments already checked."""
    return regressor(linear_acceleration, angular_velocity, angular_acceleration,
                     gravity) @ parameter_vector(mass, _ZERO3, inertia_com)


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
    w[3:, 0:3] = skew(r1)
    w[3:, 6:9] = skew(r2)
    return w


def internal_wrench_basis(w: ArrayLike) -> Matrix:
    """Return N (12, 6) with W N = 0: F = N z are the internal wrenches (Eq. 53's null space).

    N = [E6; -W_2^-1 W_1] for W = [W_1, W_2]: arm 1 exerts z at its grasp point, arm 2 the
    wrench that cancels it on the load. For Eq. 54's W that is -[z_f; z_n + (r1 - r2) x z_f]
    at grasp point 2, i.e. -z referred to grasp point 1. Needs W_2 invertible.
    """
    return _basis(_array(w, (6, 12), 'w'))


def distribute(f0: ArrayLike, w: ArrayLike, jacobians: Sequence[ArrayLike],
               biases: Sequence[ArrayLike], torque_limits: Sequence[ArrayLike],
               weights: Sequence[ArrayLike] | None = None,
               internal_wrench: ArrayLike | None = None, *,
               solver: Solver = 'auto') -> Distribution:
    """Split F0 into the two arms' wrenches on the load, W F = F0, at least weighted torque.

    See the module doc for the frames, the signs and the problem solved.

    :param f0: (6,) the total wrench on the load about its centre of mass [N, N m].
    :param w: (6, 12) W of Eq. 54 (:func:`grasp_matrix`) or of Eq. 53.
    :param jacobians: two (6, n_i) world-aligned Jacobians of the grasp points.
    :param biases: two (n_i,) B_i of Eq. 30, each arm's own inverse dynamics [N m].
    :param torque_limits: two (n_i,) [N m], finite and > 0.
    :param weights: two (n_i,) D_i's diagonals, > 0 (default 1 / torque_limits).
    :param internal_wrench: (6,) z to use instead of the optimal one (zeros: the
        minimum-norm split W^+ F0); the result then only reports torques and margins.
    :param solver: 'auto' (closed form, the QP when a limit binds) or 'quadprog' (always
        the QP); only without ``internal_wrench``.
    """
    f0 = _array(f0, (6,), 'f0')
    w = _array(w, (6, 12), 'w')
    jac = [_array(j, (6, None), f'jacobians[{i}]')
           for i, j in enumerate(_pair(jacobians, 'jacobians'))]
    shapes = [(j.shape[1],) for j in jac]
    bias = [_array(b, s, f'biases[{i}]') for i, (b, s) in enumerate(zip(
        _pair(biases, 'biases'), shapes, strict=True))]
    limits, weight, z = _checked_settings(torque_limits, weights, internal_wrench, solver,
                                          shapes)
    return _distribute(f0, w, _basis(w), jac, bias, limits, weight, z, solver)


def _distribute(f0: Vector, w: Matrix, basis: Matrix, jac: list[Matrix], bias: list[Vector],
                limits: list[Vector], weight: list[Vector], z: Vector | None,
                solver: Solver) -> Distribution:
    """Return :func:`distribute` of arguments already checked; ``basis``: N of ``w``."""
    particular = w.T @ np.linalg.solve(w @ w.T, f0)                      # W^+ F0
    active: list[int] | None = None
    if z is not None:
        method = 'fixed'
    else:
        # T(z) = t0 + tz z, both arms stacked; the cost is ||d * T(z)||^2
        t0 = np.concatenate([bias[i] + jac[i].T @ particular[6 * i:6 * i + 6]
                             for i in (0, 1)])
        tz = np.vstack([jac[i].T @ basis[6 * i:6 * i + 6] for i in (0, 1)])
        d = np.concatenate(weight)
        limit = np.concatenate(limits)
        weighted = d[:, None] * tz
        hessian = _positive_definite(weighted.T @ weighted)
        gradient = weighted.T @ (d * t0)
        z = -np.linalg.solve(hessian, gradient)                           # weighted LSQ
        method = 'closed_form'
        if solver == 'quadprog' or np.any(np.abs(t0 + tz @ z) >= limit):
            z, active, method = _solve_qp(hessian, gradient, t0, tz, d, limit)
    return _result(particular + basis @ z, z, jac, bias, limits, weight, active, method)


def distribute_for_motion(arms: Sequence[ArmModel], q: Sequence[ArrayLike],
                          qd: Sequence[ArrayLike], qdd: Sequence[ArrayLike],
                          load_com: ArrayLike, f0: ArrayLike,
                          frames: Sequence[str] | None = None,
                          weights: Sequence[ArrayLike] | None = None,
                          internal_wrench: ArrayLike | None = None, *,
                          solver: Solver = 'auto') -> Distribution:
    """Split F0 between two arms at their present motion; J, B, limits and W from the models.

    :param arms: the two arms, in the order of the result.
    :param q: two (nv,) joint positions [rad].
    :param qd: two (nv,) joint velocities [rad/s].
    :param qdd: two (nv,) joint accelerations [rad/s^2].
    :param load_com: (3,) the load's centre of mass in world [m].
    :param f0: (6,) from :func:`object_wrench` [N, N m].
    :param frames: each arm's grasp frame (default: its wrist-sensor frame, where the
        plant welds the load).
    """
    arm_pair = _pair(arms, 'arms')
    frame_names = ([arm.sensor_frame for arm in arm_pair] if frames is None
                   else list(_pair(frames, 'frames')))
    com = _array(load_com, (3,), 'load_com')
    kinematics, velocities, accelerations = [], [], []
    for i, arm in enumerate(arm_pair):
        shape = (arm.nv,)
        kinematics.append(arm.kinematics(_array(_pair(q, 'q')[i], shape, f'q[{i}]')))
        velocities.append(_array(_pair(qd, 'qd')[i], shape, f'qd[{i}]'))
        accelerations.append(_array(_pair(qdd, 'qdd')[i], shape, f'qdd[{i}]'))
    f0 = _array(f0, (6,), 'f0')
    limits, weight, z = _checked_settings([arm.torque_limits for arm in arm_pair], weights,
                                          internal_wrench, solver,
                                          [(arm.nv,) for arm in arm_pair])
    return _split(arm_pair, kinematics, frame_names, velocities, accelerations, com, f0,
                  limits, weight, z, solver)


def _split(arms: Sequence[ArmModel], kinematics: Sequence[ArmKinematics],
           frames: Sequence[str], qd: Sequence[Vector], qdd: Sequence[Vector], com: Vector,
           f0: Vector, limits: list[Vector], weight: list[Vector], z: Vector | None,
           solver: Solver) -> Distribution:
    """Return :func:`distribute_for_motion` of arguments already checked.

    ``kinematics``: each arm's at its q, which give the grasp points and J_i; B_i is Eq.
    30's inverse dynamics at (q_i, qd_i, qdd_i).
    """
    jac, bias, grasp = [], [], []
    for arm, at_q, frame, qdi, qddi in zip(arms, kinematics, frames, qd, qdd, strict=True):
        grasp.append(at_q.placement(frame).translation - com)
        jac.append(at_q.jacobian(frame, 'world'))
        bias.append(arm.inverse_dynamics(at_q.q, qdi, qddi))
    w = _grasp_matrix(*grasp)
    return _distribute(f0, w, _basis(w, grasp[1]), jac, bias, limits, weight, z, solver)


def _checked_settings(torque_limits: Sequence[ArrayLike], weights: Sequence[ArrayLike] | None,
                      internal_wrench: ArrayLike | None, solver: Solver,
                      shapes: Sequence[tuple[int]]
                      ) -> tuple[list[Vector], list[Vector], Vector | None]:
    """Return the checked limits, weights (default 1 / limits) and z of :func:`distribute`."""
    limits = [_positive(_array(v, s, f'torque_limits[{i}]'), f'torque_limits[{i}]')
              for i, (v, s) in enumerate(zip(_pair(torque_limits, 'torque_limits'), shapes,
                                             strict=True))]
    if weights is None:
        weight = [1.0 / v for v in limits]
    else:
        weight = [_positive(_array(v, s, f'weights[{i}]'), f'weights[{i}]')
                  for i, (v, s) in enumerate(zip(_pair(weights, 'weights'), shapes,
                                                 strict=True))]
    if solver not in ('auto', 'quadprog'):
        raise ValueError(f"solver must be 'auto' or 'quadprog', got {solver!r}")
    if internal_wrench is not None and solver != 'auto':
        raise ValueError('solver applies only when internal_wrench is None')
    z = None if internal_wrench is None else _array(internal_wrench, (6,), 'internal_wrench')
    return limits, weight, z


def _solve_qp(hessian: Matrix, gradient: Vector, t0: Vector, tz: Matrix, d: Vector,
              limit: Vector) -> tuple[Vector, list[int] | None, str]:
    """Minimise the cost over z with -limit <= t0 + tz z <= limit.

    quadprog minimises 1/2 x^T G x - a^T x subject to C^T x >= b; the cost is
    z^T H z + 2 g^T z + const, so G = 2 H and a = -2 g. The limits are written weighted,
    |D T| <= D limit, in the units of the cost, which keeps the slack problem well scaled.
    """
    m = t0.shape[0]
    weighted = d[:, None] * tz
    constraints = np.hstack([weighted.T, -weighted.T])                   # (6, 2m)
    bounds = np.concatenate([-d * (limit + t0), d * (t0 - limit)])
    try:
        solution = quadprog.solve_qp(2.0 * hessian, -2.0 * gradient, constraints, bounds)
        z = solution[0]
        # With a Hessian that only the ridge keeps positive definite (an internal wrench
        # that changes no torque), the dual method can stop on a point that breaks the
        # limits (z ~ 1e15 N seen) instead of saying "inconsistent": check, as it promised.
        if np.all(np.isfinite(z)) and np.all(
                np.abs(t0 + tz @ z) <= limit * (1.0 + 1e-9) + 1e-12):
            return z, [int(k) - 1 for k in solution[5]], 'quadprog'
    except ValueError as error:
        if 'inconsistent' not in str(error):
            raise
    # no z meets every limit: |D T| <= D limit + sigma, sigma (m,) = D s penalised
    size = 6 + m
    relaxed = np.zeros((size, size))
    relaxed[:6, :6] = 2.0 * hessian
    relaxed[6:, 6:] = 2.0 * VIOLATION_WEIGHT * np.eye(m)
    relaxed_constraints = np.vstack([constraints, np.hstack([np.eye(m), np.eye(m)])])
    solution = quadprog.solve_qp(relaxed, np.concatenate([-2.0 * gradient, np.zeros(m)]),
                                 relaxed_constraints, bounds)
    return solution[0][:6], None, 'quadprog_slack'


def _result(wrench: Vector, z: Vector, jac: list[Matrix], bias: list[Vector],
            limits: list[Vector], weight: list[Vector], active: list[int] | None,
            method: str) -> Distribution:
    torques = [bias[i] + jac[i].T @ wrench[6 * i:6 * i + 6] for i in (0, 1)]
    margins = [limits[i] - np.abs(torques[i]) for i in (0, 1)]
    if active is None:       # the bounds the solution sits on or beyond
        bounds = [ActiveBound(i, int(j), int(np.sign(torques[i][j])) or 1)
                  for i in (0, 1) for j in np.flatnonzero(margins[i] <= 0.0)]
    else:                    # quadprog's active set: [lower bounds, upper bounds] stacked
        m, n0 = sum(t.shape[0] for t in torques), torques[0].shape[0]
        bounds = []
        for k in sorted(active):
            sign, index = (-1, k) if k < m else (1, k - m)
            arm = 0 if index < n0 else 1
            bounds.append(ActiveBound(arm, index - arm * n0, sign))
    min_margin = float(min(margin.min() for margin in margins))
    return Distribution(
        wrenches=wrench.reshape(2, 6), internal_wrench=np.array(z, dtype=float),
        torques=torques, margins=margins, min_margin=min_margin,
        violations=np.array([max(0.0, -float(margin.min())) for margin in margins]),
        feasible=method in ('closed_form', 'quadprog') or min_margin >= 0.0,
        active_bounds=bounds, solver=method,
        cost=float(sum(np.sum((weight[i] * torques[i]) ** 2) for i in (0, 1))))


def _basis(w: Matrix, r2: Vector | None = None) -> Matrix:
    """Return N of :func:`internal_wrench_basis`; refuse a W_2 that is (nearly) singular.

    ``r2``: W is Eq. 54's with this r_2. Then W_2 = [[E, 0], [S2, E]] and its inverse
    [[E, 0], [-S2, E]] both have a 2-norm of at most 1 + |r2|, so cond(W_2) <= (1 + |r2|)^2:
    below _MAX_CONDITION the check needs no singular value decomposition.
    """
    left, right = w[:, :6], w[:, 6:]
    known_good = r2 is not None and (1.0 + float(np.linalg.norm(r2))) ** 2 < _MAX_CONDITION
    if not known_good and not np.linalg.cond(right) < _MAX_CONDITION:
        raise ValueError('w: its right 6x6 block (arm 2) must be invertible, got condition '
                         f'number {np.linalg.cond(right):.3g}')
    return np.vstack([np.eye(6), -np.linalg.solve(right, left)])


def _positive_definite(hessian: Matrix) -> Matrix:
    """Return the symmetric Hessian, with a ridge if some z (nearly) changes no torque.

    That happens only when both arms are singular along one internal wrench (or have
    fewer than six joints between them); the ridge keeps the condition number at or below
    1 / _RIDGE (quadprog needs G > 0) and picks the least such internal wrench.
    """
    hessian = 0.5 * (hessian + hessian.T)
    eigenvalues = np.linalg.eigvalsh(hessian)
    floor = _RIDGE * eigenvalues[-1] if eigenvalues[-1] > _NEGLIGIBLE else 1.0
    if eigenvalues[0] >= floor:
        return hessian
    return hessian + (floor - eigenvalues[0]) * np.eye(6)


def _pair(values: Sequence, name: str) -> Sequence:
    if isinstance(values, (str, bytes)) or not hasattr(values, '__len__') \
            or len(values) != 2:
        raise ValueError(f'{name} must hold one entry per arm (two), got {values!r}')
    return values


def _array(value: ArrayLike, shape: tuple[int | None, ...], name: str) -> Vector:
    """Return ``value`` as a finite float64 array of ``shape`` (None: any length)."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f'{name} must be numeric, got {value!r}') from error
    if array.shape != shape and (array.ndim != len(shape) or any(   # != : the common case
            want is not None and have != want for have, want in zip(array.shape, shape,
                                                                    strict=True))):
        want = tuple('n' if s is None else s for s in shape)
        raise ValueError(f'{name} must have shape {want}, got {array.shape}')
    if array.size == 0 and None in shape:
        raise ValueError(f'{name} must not be empty')
    if not np.isfinite(array).all():
        raise ValueError(f'{name} must be finite, got {array}')
    return array


def _positive(array: Vector, name: str) -> Vector:
    if not np.all(array > 0):
        raise ValueError(f'{name} must be > 0, got {array}')
    return array


# --- Strategy 1 in the loop: the known load's wrench along the planned motion, shared ----

@dataclass(frozen=True)
class KnownLoad:
    """The load as the estimator knows it, in the follower's sensor frame (where L lives).

    :ivar mass: [kg] > 0.
    :ivar com: (3,) centre of mass r2 in the follower's sensor frame [m] (Eq. 11).
    :ivar inertia: (3, 3) about the centre of mass, sensor-frame axes [kg m^2] (I_c, Eq. 16).
    """

    mass: float
    com: Vector
    inertia: Matrix

    def __post_init__(self) -> None:
        """Refuse what no rigid body is (the supervisor only takes converged estimates)."""
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f'load mass must be > 0 kg, got {self.mass!r}')
        _array(self.com, (3,), 'com')
        inertia = _array(self.inertia, (3, 3), 'inertia')
        if not np.allclose(inertia, inertia.T, atol=1e-9):
            raise ValueError(f'load inertia must be symmetric, got {inertia.tolist()}')


@dataclass(frozen=True)
class Share:
    """One step of :class:`LoadSharing`.

    ``leader_wrench`` and ``follower_wrench`` are F_1, F_2 of the distribution: what each
    arm exerts on the load at its grasp point (its sensor origin), world axes [N, N m].
    """

    object_wrench: Vector        # F0 (6,), about the planned centre of mass, world axes
    leader_wrench: Vector
    follower_wrench: Vector
    distribution: Distribution


class LoadSharing:
    """Strategy 1 for one step: the follower's share of the known load along the plan.

    The object moves with the leader's sensor frame, whose planned motion follows from the
    leader's reference (q_d, qd_d, qdd_d): the paper's leader tracks the object's path.
    Through the grasp, measured now as X = T1^-1 T2 (Eq. 5, from both arms' joint states),
    that gives the planned motion of the load's centre of mass, F0 by Eqs. 33-34
    (:func:`object_wrench`) and the follower's planned joint accelerations; the arms'
    present configurations give J_i and B_i, and :func:`distribute` the split.

    The follower's planned acceleration: its sensor frame moves with the object, so its
    classical acceleration [a2; dw] (sensor axes) is the leader frame's carried through X,
    and qdd_2 = J2^-1 ([a2; dw] - c2(q2, qd2)) with c2 the classical acceleration at
    qdd = 0 (least squares, so a near-singular follower degrades gracefully).
    """

    def __init__(self, leader: ArmModel, follower: ArmModel,
                 weights: Sequence[ArrayLike] | None = None,
                 internal_wrench: ArrayLike | None = None) -> None:
        """Use both arms' models (limits included); gravity is the leader model's."""
        self.leader, self.follower = leader, follower
        self.weights = weights
        self.internal_wrench = internal_wrench
        self.gravity = leader.gravity
        self._settings: tuple[list[Vector], list[Vector], Vector | None] | None = None
        self._follower_rest = np.zeros(follower.nv)
        self._follower_rest.flags.writeable = False

    def step(self, load: KnownLoad, q1: Vector, qd1: Vector, reference, q2: Vector,
             qd2: Vector, kinematics: tuple[ArmKinematics, ArmKinematics] | None = None
             ) -> Share:
        """Return F0 and its split for the arms at (q_i, qd_i), the leader's plan ``reference``.

        Every input is checked here, once; what this computes from them is not checked again.

        :param reference: the leader's JointSample (q, qd, qdd) for this step.
        :param kinematics: both arms' :class:`ArmKinematics` at q1 and q2, to share them with
            the rest of the caller's step (default: made here).
        """
        leader, follower = self.leader, self.follower
        n1, n2 = (leader.nv,), (follower.nv,)
        q1, qd1 = _array(q1, n1, 'q1'), _array(qd1, n1, 'qd1')
        q_ref = _array(reference.q, n1, 'reference.q')
        qd_ref = _array(reference.qd, n1, 'reference.qd')
        qdd_ref = _array(reference.qdd, n1, 'reference.qdd')
        q2, qd2 = _array(q2, n2, 'q2'), _array(qd2, n2, 'qd2')
        if self._settings is None:        # the arms' limits and the weights do not change
            self._settings = _checked_settings(
                [leader.torque_limits, follower.torque_limits], self.weights,
                self.internal_wrench, 'auto', [n1, n2])
        at_q1, at_q2 = _step_kinematics(leader, follower, q1, q2, kinematics)
        sensor1, sensor2 = leader.sensor_frame, follower.sensor_frame
        worldMsensor2 = at_q2.placement(sensor2)
        leaderMfollower = at_q1.placement(sensor1).actInv(worldMsensor2)
        planned, twist, acceleration = leader.frame_motion(q_ref, qd_ref, qdd_ref, sensor1)
        w = twist[3:]
        a, dw = acceleration[:3], acceleration[3:]

        def carried(r: Vector) -> Vector:   # classical acceleration of a point fixed at r
            return a + cross(dw, r) + cross(w, cross(w, r))

        com = np.asarray(load.com, dtype=float)
        com_leader = leaderMfollower.act(com)
        rotation = planned.rotation
        rotation_follower = rotation @ leaderMfollower.rotation
        inertia = np.asarray(load.inertia, dtype=float)
        f0 = _object_wrench(float(load.mass),
                            rotation_follower @ inertia @ rotation_follower.T,
                            rotation @ carried(com_leader), rotation @ w, rotation @ dw,
                            self.gravity)
        # the follower's planned joint accelerations (sensor axes of the follower)
        target = np.concatenate([leaderMfollower.rotation.T @ carried(leaderMfollower.translation),
                                 leaderMfollower.rotation.T @ dw])
        _, _, drift = follower.frame_motion(q2, qd2, self._follower_rest, sensor2)
        jacobian2 = at_q2.jacobian(sensor2, 'local')
        qdd2 = np.linalg.lstsq(jacobian2, target - drift, rcond=None)[0]
        limits, weight, z = self._settings
        split = _split((leader, follower), (at_q1, at_q2), (sensor1, sensor2), (qd1, qd2),
                       (qdd_ref, qdd2), worldMsensor2.act(com), f0, limits, weight, z,
                       'auto')
        return Share(f0, split.wrenches[0].copy(), split.wrenches[1].copy(), split)


def _kinematics_at(arm: ArmModel, q: Vector, kinematics: ArmKinematics | None
                   ) -> ArmKinematics:
    """Return ``kinematics`` after checking it is ``arm``'s at ``q``, or make it."""
    if kinematics is None:
        return arm.kinematics(q)
    if kinematics.arm is not arm:
        raise ValueError(f'kinematics: of another arm than {arm.model.name!r}')
    at = kinematics.q
    q = np.asarray(q, dtype=float)
    if not (at.tobytes() == q.tobytes() or np.array_equal(at, q)):  # bytes: fast, NaN too
        raise ValueError(f'kinematics: at q = {at.tolist()}, not at q = {q.tolist()}')
    return kinematics


def _step_kinematics(leader: ArmModel, follower: ArmModel, q1: Vector, q2: Vector,
                     kinematics: tuple[ArmKinematics, ArmKinematics] | None
                     ) -> tuple[ArmKinematics, ArmKinematics]:
    """Return both arms' kinematics of this step: the caller's (checked) or new ones."""
    if kinematics is None:
        return leader.kinematics(q1), follower.kinematics(q2)
    at_q1, at_q2 = _pair(kinematics, 'kinematics')
    return _kinematics_at(leader, q1, at_q1), _kinematics_at(follower, q2, at_q2)


def cross(a: Vector, b: Vector) -> Vector:
    """Return a x b for two (3,) vectors (np.cross costs 10x this on 3-vectors)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def about_origin(wrench: Vector, point: Vector) -> Vector:
    """Return a wrench at ``point`` (world axes) as the same wrench about the world origin."""
    return np.concatenate([wrench[:3], wrench[3:] + cross(point, wrench[:3])])


def in_frame(wrench: Vector, worldMframe) -> Vector:
    """Return a wrench about the world origin (world axes) at a frame's origin, in its axes.

    ``worldMframe``: the frame's pinocchio SE3 (what ``worldMframe.actInv`` does to a
    pin.Force).
    """
    rotation, origin = worldMframe.rotation, worldMframe.translation
    return np.concatenate([rotation.T @ wrench[:3],
                           rotation.T @ (wrench[3:] - cross(origin, wrench[:3]))])


def follower_capacity_at(follower: ArmModel, q2: Vector, qd2: Vector, point: Vector,
                         margin: float, share: Vector | None = None,
                         kinematics: ArmKinematics | None = None):
    """Return :func:`compensation.follower_capacity` for a wrench the follower adds at ``point``.

    The wrench (world axes, about ``point``, the leader's end effector for Strategy 2) is
    exerted at the follower's grasp: T2 = B2(q2, qd2, 0) + J2^T (share + w moved there),
    J2 world-aligned at the follower's sensor origin. ``share``: the follower's wrench
    already asked for (Strategy 1's F2 at its grasp, world axes), None for none.
    ``kinematics``: the follower's :class:`ArmKinematics` at q2, if the caller has it.
    """
    from dualarm_control.compensation import follower_capacity

    at_q2 = _kinematics_at(follower, q2, kinematics)
    p2 = at_q2.placement(follower.sensor_frame).translation
    jacobian = at_q2.jacobian(follower.sensor_frame, 'world')
    shift = np.eye(6)
    shift[3:, :3] = skew(np.asarray(point, dtype=float) - p2)     # n2 = n + (p - p2) x f
    bias = follower.inverse_dynamics(q2, qd2, np.zeros(follower.nv))
    if share is not None:
        bias = bias + jacobian.T @ share
    return follower_capacity(bias, jacobian.T @ shift, follower.torque_limits, margin)


@dataclass(frozen=True)
class StrategyOneStep:
    """What Strategy 1 sends the arms for one step; wrenches on the load, world, about 0."""

    follower_wrench: Vector     # (6,) the follower's (its desired wrench is added to it)
    leader_wrench: Vector       # (6,) the leader's feed-forward share F1
    handover: float             # [0, 1]: the distribution's share in what is sent
    share: Share | None         # None while the load is unknown
    fallback: object            # the Strategy 2 step (CompensationResult), None without


class KnownLoadStrategy:
    """Strategy 1 in the loop, with Strategy 2 as the net before and under it.

    Before the load is known (no converged estimate yet), the leader carries the load by
    position control and :class:`~dualarm_control.compensation.SaturationCompensation`
    (Strategy 2) has the follower take what the leader cannot. Once a load is set, its
    distribution (:class:`LoadSharing`) is faded in over ``handover_steps``: the follower's
    wrench goes linearly from Strategy 2's to F2 and the leader's feed-forward from zero
    to F1. Then Strategy 2 starts afresh (nothing integrated) on top of the distribution:
    with a good estimate the leader's error stays inside delta and it never acts; with a
    wrong one it takes over what the leader still lacks, as it would without an estimate.
    A newer estimate replaces the load at once (the estimate moves slowly once converged).
    """

    def __init__(self, sharing: LoadSharing, fallback, handover_steps: int) -> None:
        """``fallback``: a SaturationCompensation or None; ``handover_steps`` >= 1."""
        if handover_steps < 1:
            raise ValueError(f'handover_steps must be >= 1, got {handover_steps}')
        self.sharing, self.fallback = sharing, fallback
        self.handover_steps = handover_steps
        self.load: KnownLoad | None = None
        self._since = 0           # steps since the load became known

    def set_load(self, load: KnownLoad | None) -> None:
        """Use ``load`` from the next step on; None forgets it (back to Strategy 2 alone)."""
        if load is None or self.load is None:
            self._since = 0
        self.load = load

    def _fraction(self) -> float:
        return min(self._since / self.handover_steps, 1.0)

    def restart(self) -> None:
        """Fade the distribution in again (the strategy was switched to this one)."""
        self._since = 0

    def step(self, q1: Vector, qd1: Vector, reference, q2: Vector, qd2: Vector,
             jacobian1: Matrix, error: Vector, torque_required: Vector,
             torque_limit: Vector,
             kinematics: tuple[ArmKinematics, ArmKinematics] | None = None,
             period: float | None = None) -> StrategyOneStep:
        """One step: the arms' state, the leader's plan and tracking (for Strategy 2).

        :param jacobian1: the leader's world-aligned Jacobian at its end effector.
        :param error: x1d - x1 (3,) [m]; :param torque_required: the leader's, before its
            clamp [N m]; :param torque_limit: its limits [N m].
        :param kinematics: both arms' :class:`ArmKinematics` at q1 and q2, if the caller
            has them (default: made here); every part of the step shares them.
        :param period: the time since the step before [s], for Strategy 2's integrals
            (default: its ``dt``).
        """
        leader, follower = self.sharing.leader, self.sharing.follower
        kinematics = _step_kinematics(leader, follower, q1, q2, kinematics)
        at_q1, at_q2 = kinematics
        share = (None if self.load is None
                 else self.sharing.step(self.load, q1, qd1, reference, q2, qd2, kinematics))
        fallback, fallback_wrench = None, np.zeros(6)
        if self.fallback is not None:
            point1 = at_q1.placement().translation
            capacity = follower_capacity_at(
                follower, q2, qd2, point1, self.fallback.margin,
                None if share is None else self._fraction() * share.follower_wrench, at_q2)
            fallback = self.fallback.update(jacobian1, error, torque_required, torque_limit,
                                            capacity, period)
            fallback_wrench = about_origin(fallback.follower_wrench, point1)
        if share is None:
            return StrategyOneStep(fallback_wrench, np.zeros(6), 0.0, None, fallback)
        f1 = about_origin(share.leader_wrench, at_q1.placement(leader.sensor_frame).translation)
        f2 = about_origin(share.follower_wrench,
                          at_q2.placement(follower.sensor_frame).translation)
        self._since += 1
        s = self._fraction()
        if self._since < self.handover_steps:
            return StrategyOneStep(s * f2 + (1.0 - s) * fallback_wrench, s * f1, s, share,
                                   fallback)
        if self._since == self.handover_steps:
            if self.fallback is not None:
                self.fallback.reset()        # Strategy 2 starts afresh under the split
            return StrategyOneStep(f2, f1, 1.0, share, fallback)
        return StrategyOneStep(f2 + fallback_wrench, f1, 1.0, share, fallback)
