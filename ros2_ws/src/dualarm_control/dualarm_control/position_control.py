"""The leader's position control (Eqs. 23-24, 30-31), with no knowledge of the load.

The law is computed torque on the leader's own model plus PD feedback:

    T1 = B1(q, qd, qdd_d + Kp (q_d - q) + Kd (qd_d - qd)),     B1 of Eq. 30,

clamped at the joints' torque limits. The load enters only through the wrist, as the
disturbance J1^T F1 of Eq. 31, which the feedback rejects while no joint saturates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dualarm_control.arm_model import ArmModel
from dualarm_control.trajectory import JointSample

Vector = NDArray[np.float64]


@dataclass(frozen=True)
class LeaderGains:
    """Computed-torque gains, the same for every joint: Kp = omega^2, Kd = 2 zeta omega.

    :ivar omega: closed-loop natural frequency [rad/s]; :ivar zeta: damping ratio [1].
    """

    omega: float = 60.0
    zeta: float = 1.0

    def __post_init__(self) -> None:
        """Refuse gains that do not make a stable loop."""
        if not (self.omega > 0 and self.zeta > 0):
            raise ValueError(f'leader gains need omega > 0 and zeta > 0, got {self}')


@dataclass(frozen=True)
class LeaderOutput:
    """One step of the leader law."""

    torque: Vector            # command after the clamp [N m]
    torque_required: Vector   # what the law asked for before the clamp [N m]
    at_limit: NDArray[np.bool_]   # Eq. 23: the required torque is beyond the limit
    position_error: Vector    # x1 - x1d of the end effector, world axes [m]
    error_norm: float         # eps = |x1 - x1d| (Eq. 24) [m]


class LeaderController:
    """Track a joint trajectory with the leader arm."""

    def __init__(self, arm: ArmModel, gains: LeaderGains | None = None) -> None:
        """Use ``arm``'s own model (no load) and torque limits."""
        self.arm = arm
        self.gains = gains or LeaderGains()
        self._kp = self.gains.omega ** 2
        self._kd = 2.0 * self.gains.zeta * self.gains.omega
        self._limit = arm.torque_limits

    def update(self, q: Vector, qd: Vector, desired: JointSample) -> LeaderOutput:
        """Return the torques for the measured (q, qd) and the desired sample."""
        qdd_command = desired.qdd + self._kp * (desired.q - q) + self._kd * (desired.qd - qd)
        required = self.arm.inverse_dynamics(q, qd, qdd_command)
        torque = np.minimum(np.maximum(required, -self._limit), self._limit)
        error = (self.arm.placement(q).translation
                 - self.arm.placement(desired.q).translation)
        return LeaderOutput(torque=torque, torque_required=required,
                            at_limit=joints_at_limit(required, self._limit),
                            position_error=error, error_norm=position_error_norm(error))


def joints_at_limit(required: Vector, limit: Vector) -> NDArray[np.bool_]:
    """Eq. 23: which joints need more torque than they can give, |T1_j| >= T1max_j."""
    return np.abs(required) >= limit


def position_error_norm(error: Vector) -> float:
    """Eq. 24: eps = |x1 - x1d|, the end effector's position error [m]."""
    return float(np.linalg.norm(error))
