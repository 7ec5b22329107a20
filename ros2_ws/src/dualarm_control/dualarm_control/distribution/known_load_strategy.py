"""Strategy 1 in the loop: the known load's split faded in, Strategy 2 the net under it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dualarm_control.arm_model import ArmKinematics, ArmModel
from dualarm_control.distribution.load_sharing import (
    KnownLoad,
    LoadSharing,
    Share,
    _kinematics_at,
    _step_kinematics,
)
from dualarm_control.distribution.spatial import about_origin

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

_IDENTITY6 = np.eye(6)
_IDENTITY6.flags.writeable = False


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
    sensor = follower.sensor_frame
    jacobian = at_q2.jacobian(sensor, 'world')
    x, y, z = (np.asarray(point, dtype=float) - at_q2.translation(sensor)).tolist()
    shift = _IDENTITY6.copy()                  # n2 = n + (p - p2) x f: skew(p - p2) below
    shift[3, 1], shift[3, 2], shift[4, 0] = -z, y, z
    shift[4, 2], shift[5, 0], shift[5, 1] = -x, -y, x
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

    def step(self, q1: Vector, qd1: Vector, reference, q2: Vector, qd2: Vector, *,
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
            point1 = at_q1.translation()
            capacity = follower_capacity_at(
                follower, q2, qd2, point1, self.fallback.margin,
                None if share is None else self._fraction() * share.follower_wrench, at_q2)
            fallback = self.fallback.update(jacobian1, error, torque_required, torque_limit,
                                            capacity, period)
            fallback_wrench = about_origin(fallback.follower_wrench, point1)
        if share is None:
            return StrategyOneStep(fallback_wrench, np.zeros(6), 0.0, None, fallback)
        f1 = about_origin(share.leader_wrench, at_q1.translation(leader.sensor_frame))
        f2 = about_origin(share.follower_wrench, at_q2.translation(follower.sensor_frame))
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

