"""Strategy 1 for one step: the known load's wrench along the leader's plan, and its split.

:class:`LoadSharing` takes a :class:`KnownLoad` (the estimator's, in the follower's sensor
frame) and returns its :class:`Share`: F0 along the planned motion, split by
:mod:`dualarm_control.distribution.optimal_distribution`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm_control.arm_model import ArmKinematics, ArmModel
from dualarm_control.distribution.arguments import _array, _pair
from dualarm_control.distribution.optimal_distribution import (
    Distribution,
    _checked_settings,
    _split,
)
from dualarm_control.distribution.spatial import _object_wrench
from dualarm_control.lean_linalg import lstsq

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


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
    (:func:`~dualarm_control.distribution.spatial.object_wrench`) and the follower's planned
    joint accelerations; the arms' present configurations give J_i and B_i, and
    :func:`~dualarm_control.distribution.optimal_distribution.distribute` the split.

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
        q1, qd1, q_ref, qd_ref, qdd_ref, q2, qd2 = _checked(
            (q1, qd1, reference.q, reference.qd, reference.qdd, q2, qd2),
            (n1, n1, n1, n1, n1, n2, n2),
            ('q1', 'qd1', 'reference.q', 'reference.qd', 'reference.qdd', 'q2', 'qd2'))
        if self._settings is None:        # the arms' limits and the weights do not change
            self._settings = _checked_settings(
                [leader.torque_limits, follower.torque_limits], self.weights,
                self.internal_wrench, 'auto', [n1, n2])
        at_q1, at_q2 = _step_kinematics(leader, follower, q1, q2, kinematics)
        sensor1, sensor2 = leader.sensor_frame, follower.sensor_frame
        worldMsensor2 = at_q2.placement(sensor2)
        leaderMfollower = at_q1.placement(sensor1).actInv(worldMsensor2)
        planned, twist, acceleration = leader.frame_motion(q_ref, qd_ref, qdd_ref, sensor1)
        w, dw = twist[3:], acceleration[3:]
        carried = _carried(acceleration.tolist(), w.tolist())
        com = np.asarray(load.com, dtype=float)
        rotation = planned.rotation
        between = leaderMfollower.rotation
        rotation_follower = rotation @ between
        inertia = np.asarray(load.inertia, dtype=float)
        f0 = _object_wrench(float(load.mass),
                            rotation_follower @ inertia @ rotation_follower.T,
                            rotation @ carried(leaderMfollower.act(com)), rotation @ w,
                            rotation @ dw, self.gravity)
        # the follower's planned joint accelerations (sensor axes of the follower)
        target = np.concatenate([between.T @ carried(leaderMfollower.translation),
                                 between.T @ dw])
        drift = follower.frame_drift(q2, qd2, sensor2)
        qdd2 = lstsq(at_q2.jacobian(sensor2, 'local'), target - drift)
        limits, weight, z = self._settings
        split = _split((leader, follower), (at_q1, at_q2), (sensor1, sensor2), (qd1, qd2),
                       (qdd_ref, qdd2), worldMsensor2.act(com), f0, limits, weight, z,
                       'auto')
        return Share(f0, split.wrenches[0].copy(), split.wrenches[1].copy(), split)


def _carried(acceleration: list[float], w: list[float]):
    """Return r -> a + dw x r + w x (w x r): the classical acceleration of a point fixed at r.

    ``acceleration`` [a; dw] and ``w`` of the frame r is fixed in, as floats; r (3,) in its
    axes. The products written out as :func:`spatial.cross` computes them.
    """
    ax, ay, az, dx, dy, dz = acceleration
    wx, wy, wz = w

    def carried(r: Vector) -> Vector:
        x, y, z = r.tolist()
        ux, uy, uz = wy * z - wz * y, wz * x - wx * z, wx * y - wy * x        # w x r
        return np.array([ax + (dy * z - dz * y) + (wy * uz - wz * uy),
                         ay + (dz * x - dx * z) + (wz * ux - wx * uz),
                         az + (dx * y - dy * x) + (wx * uy - wy * ux)])

    return carried


def _checked(values: Sequence[ArrayLike], shapes: Sequence[tuple[int, ...]],
             names: Sequence[str]) -> list[Vector]:
    """Return ``values`` as finite float64 arrays of ``shapes`` (arguments._array, at once)."""
    arrays = [np.asarray(v, dtype=float) for v in values]
    if all(a.shape == s for a, s in zip(arrays, shapes, strict=True)) \
            and np.isfinite(np.concatenate(arrays)).all():
        return arrays
    return [_array(v, s, n) for v, s, n in zip(values, shapes, names, strict=True)]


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

