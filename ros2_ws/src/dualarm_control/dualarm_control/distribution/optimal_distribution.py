"""Strategy 1: the optimal distribution of a known load, at least weighted torque (Eqs. 30-32).

Once the load is known (estimated by :mod:`dualarm_control.estimation`, Eqs. 1-22), the
paper hands it to an existing known-load method; this is one after Zheng & Luh (1988): the
two arms share the load's wrench so that their weighted joint torques are smallest, within
every joint's torque limit.

Frames and signs (world axes throughout): F_i, F0, r_i and W are those of
:mod:`dualarm_control.distribution.spatial`, and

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
(:func:`~dualarm_control.distribution.spatial.internal_wrench_basis`): N z is a pair of
wrenches that cancel on the load and only squeeze, stretch or twist it. z (6,) [N, N m] is
the internal wrench arm 1 exerts on the load at grasp point 1; arm 2 exerts -z, referred to
grasp point 1. :func:`distribute` minimises the weighted torque norm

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
from functools import cached_property
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
import quadprog

from dualarm_control.arm_model import ArmKinematics, ArmModel
from dualarm_control.distribution.arguments import _array, _pair, _positive
from dualarm_control.distribution.spatial import _basis, _grasp_matrix, _known_good
from dualarm_control.lean_linalg import solve

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Solver = Literal['auto', 'quadprog']

# Weight of the squared weighted limit violation against the cost, when no split meets
# every limit (both are in the units of D T squared).
VIOLATION_WEIGHT = 1e6
# Smallest eigenvalue of the cost's Hessian in z, relative to its largest.
_RIDGE = 1e-10
# A Hessian whose largest eigenvalue is below this moves no torque at all (Jacobians of
# 1e-160 gave 1e-320, a subnormal whose ridge lost every digit: internal wrenches of 1e126
# N that broke the balance of W F = F0); it is ridged as a zero one.
_NEGLIGIBLE = 1e-100


class ActiveBound(NamedTuple):
    """A torque limit the solution sits on (or beyond): T[arm][joint] = sign * limit."""

    arm: int     # 0 or 1, in the order of ``jacobians``
    joint: int   # index in that arm's joints
    sign: int    # +1 the upper limit, -1 the lower


class Distribution:
    """The split of F0 between two arms and what it costs their joints.

    ``solver`` is 'closed_form' (the weighted least-squares optimum meets every limit),
    'quadprog' (a limit is active, or the QP was asked for), 'quadprog_slack' (no split
    meets every limit: the least violating one) or 'fixed' (the caller chose the internal
    wrench). ``active_bounds`` is quadprog's active set on the 'quadprog' path (those
    torques sit on their limit up to rounding, so a margin may read -1e-15), and otherwise
    the bounds with margin <= 0 (none for 'closed_form').

    The wrenches are the result; what they cost (torques, margins and the rest) is
    computed from them on first access, so that a control step that only sends the
    wrenches does not pay for the report. Read-only: the arrays are shared.

    :ivar wrenches: (2, 6) F_i, arm i on the load at p_i, world [N, N m].
    :ivar internal_wrench: (6,) z: F = W^+ F0 + N z [N, N m].
    :ivar torques: T_i = B_i + J_i^T F_i, (n_i,) each [N m].
    :ivar margins: limit_i - |T_i|, (n_i,) each [N m]; < 0 violated.
    :ivar min_margin: smallest margin over both arms [N m].
    :ivar violations: (2,) each arm's worst max(0, |T| - limit) [N m].
    :ivar feasible: every |T_ij| <= limit_ij (by quadprog: up to rounding).
    :ivar active_bounds: list of :class:`ActiveBound`.
    :ivar solver: see above.
    :ivar cost: sum_i ||D_i T_i||^2 [units of D T squared].
    """

    def __init__(self, wrench: Vector, z: Vector, jac: list[Matrix], bias: list[Vector],
                 limits: list[Vector], weight: list[Vector], active: list[int] | None,
                 method: str) -> None:
        """Keep the split F (12,) of internal wrench z and what its report needs."""
        self.wrenches: Vector = wrench.reshape(2, 6)
        self.internal_wrench: Vector = np.array(z, dtype=float)
        self.solver = method
        self._inputs = (wrench, jac, bias, limits, weight, active)

    @cached_property
    def torques(self) -> list[Vector]:
        """T_i = B_i + J_i^T F_i, (n_i,) each [N m]."""
        wrench, jac, bias = self._inputs[:3]
        return [bias[i] + jac[i].T @ wrench[6 * i:6 * i + 6] for i in (0, 1)]

    @cached_property
    def margins(self) -> list[Vector]:
        """limit_i - |T_i|, (n_i,) each [N m]; < 0 violated."""
        limits, torques = self._inputs[3], self.torques
        return [limits[i] - np.abs(torques[i]) for i in (0, 1)]

    @cached_property
    def min_margin(self) -> float:
        """The smallest margin over both arms [N m]."""
        return float(min(margin.min() for margin in self.margins))

    @cached_property
    def violations(self) -> Vector:
        """(2,) each arm's worst max(0, |T| - limit) [N m]."""
        return np.array([max(0.0, -float(margin.min())) for margin in self.margins])

    @cached_property
    def feasible(self) -> bool:
        """Whether every |T_ij| <= limit_ij (by quadprog: up to rounding)."""
        return self.solver in ('closed_form', 'quadprog') or self.min_margin >= 0.0

    @cached_property
    def active_bounds(self) -> list[ActiveBound]:
        """The torque limits the solution sits on (see the class doc)."""
        active, torques, margins = self._inputs[5], self.torques, self.margins
        if active is None:       # the bounds the solution sits on or beyond
            return [ActiveBound(i, int(j), int(np.sign(torques[i][j])) or 1)
                    for i in (0, 1) for j in np.flatnonzero(margins[i] <= 0.0)]
        # quadprog's active set: [lower bounds, upper bounds] stacked
        m, n0 = sum(t.shape[0] for t in torques), torques[0].shape[0]
        bounds = []
        for k in sorted(active):
            sign, index = (-1, k) if k < m else (1, k - m)
            arm = 0 if index < n0 else 1
            bounds.append(ActiveBound(arm, index - arm * n0, sign))
        return bounds

    @cached_property
    def cost(self) -> float:
        """sum_i ||D_i T_i||^2 [units of D T squared]."""
        weight, torques = self._inputs[4], self.torques
        return float(sum(np.sum((weight[i] * torques[i]) ** 2) for i in (0, 1)))

    def __repr__(self) -> str:
        """Show the split and how it was found."""
        return (f'Distribution(wrenches={self.wrenches.tolist()}, '
                f'internal_wrench={self.internal_wrench.tolist()}, solver={self.solver!r})')


def distribute(f0: ArrayLike, w: ArrayLike, jacobians: Sequence[ArrayLike],
               biases: Sequence[ArrayLike], torque_limits: Sequence[ArrayLike],
               weights: Sequence[ArrayLike] | None = None,
               internal_wrench: ArrayLike | None = None, *,
               solver: Solver = 'auto') -> Distribution:
    """Split F0 into the two arms' wrenches on the load, W F = F0, at least weighted torque.

    See the module doc for the frames, the signs and the problem solved.

    :param f0: (6,) the total wrench on the load about its centre of mass [N, N m].
    :param w: (6, 12) W of Eq. 54
        (:func:`~dualarm_control.distribution.spatial.grasp_matrix`) or of Eq. 53.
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


def _distribute(f0: Vector, w: Matrix, basis: Matrix | None, jac: list[Matrix],
                bias: list[Vector], limits: list[Vector], weight: list[Vector],
                z: Vector | None, solver: Solver, r2: Vector | None = None) -> Distribution:
    """Return :func:`distribute` of arguments already checked.

    ``basis``: N of ``w``, or None for :func:`_basis` of ``w`` and ``r2`` (W is Eq. 54's
    with this r_2) where it is needed: not for z = 0, whose N z is zero.
    """
    particular = w.T @ solve(w @ w.T, f0)                                # W^+ F0
    active: list[int] | None = None
    if z is not None:
        if basis is None and not z.any():
            # N 0 is +0 in every entry (a product sums from +0), and so is + 0.0 here
            return Distribution(particular + 0.0, z, jac, bias, limits, weight, None, 'fixed')
        method = 'fixed'
        if basis is None:
            basis = _basis(w, r2)
    else:
        if basis is None:
            basis = _basis(w, r2)
        # T(z) = t0 + tz z, both arms stacked; the cost is ||d * T(z)||^2
        t0 = np.concatenate([bias[i] + jac[i].T @ particular[6 * i:6 * i + 6]
                             for i in (0, 1)])
        tz = np.vstack([jac[i].T @ basis[6 * i:6 * i + 6] for i in (0, 1)])
        d = np.concatenate(weight)
        limit = np.concatenate(limits)
        weighted = d[:, None] * tz
        hessian = _positive_definite(weighted.T @ weighted)
        gradient = weighted.T @ (d * t0)
        z = -solve(hessian, gradient)                                     # weighted LSQ
        method = 'closed_form'
        if solver == 'quadprog' or np.any(np.abs(t0 + tz @ z) >= limit):
            z, active, method = _solve_qp(hessian, gradient, t0, tz, d, limit)
    return Distribution(particular + basis @ z, z, jac, bias, limits, weight, active, method)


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
    :param f0: (6,) from :func:`~dualarm_control.distribution.spatial.object_wrench`
        [N, N m].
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
        grasp.append(at_q.translation(frame) - com)
        jac.append(at_q.jacobian(frame, 'world'))
        bias.append(arm.inverse_dynamics(at_q.q, qdi, qddi))
    w = _grasp_matrix(*grasp)
    basis = None if _known_good(grasp[1]) else _basis(w, grasp[1])    # refuses a bad W_2
    return _distribute(f0, w, basis, jac, bias, limits, weight, z, solver, grasp[1])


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


