"""The follower's force control (the paper's Fig. 2, Eqs. 27-28).

Signs (the hardware contract, docs/hardware.md): the wrist sensor reads F_c, the wrench the load
exerts on the follower, at the sensor origin in the sensor frame. The follower exerts
w2 = -F_c on the load. Its desired wrench on the load is F_d, and the compensating wrench
dF1 of the supervisor is added to it (Eq. 28: F2' = F2 + dF1), both in the sensor frame.

Eq. 27 prints F_f = F_d - (dF1 + F_c) with F_c the sensor's reaction; in these signs the
force error the controller drives to zero is

    F_f = (F_d + dF1) - w2 = F_d + dF1 + F_c,

and the torque is the follower's own model with the commanded wrench mapped by J2^T:

    T2 = B2(q, qd, qdd_est) + J2^T (F_d + dF1 + Kp F_f + Ki int F_f dt),

where J2 is the sensor frame's LOCAL Jacobian (so J2^T maps a wrench in the sensor frame)
and qdd_est is the follower's measured acceleration (a backward difference of its joint
velocities): the follower moves with the object, and its own inertia must not show up as a
force error. Through the rigid grasp the wrench answers the torque within the step, so the
proportional gain must stay below 1 and the integral gain below 1 / dt.

Default gains: kp = 0.8 takes most of a force error within a step; ki = 2 1/s only trims
what stays (a model's gravity error, a desired wrench held), for a fast integral adds lag
where the chain's loop has least margin. With the leader's damping (position_control.
LeaderGains) they hold the scenarios in lockstep at 1 and 4 ms and in the twin under the
five-process graph's timing scaled up to 2-3 times (scripts/realtime_margin.py); light
loads bind the two arms tightly and are the hard case (a 0.5 kg bar with gravity). The
earlier kp = 0.7, ki = 20 1/s (from a stability map at 1 ms) did not take a command one
period late at 4 ms. Without the acceleration feed-forward every case grew.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm_control.arm_model import ArmModel
from dualarm_control.config import (
    GRAVITY_PARAMETER,
    ParameterSpec,
    role_arm,
    role_arm_parameters,
    setting,
    setting_specs,
    settings_from,
)
from dualarm_control.exchange import clock_mode_parameter, control_period_parameter

Vector = NDArray[np.float64]


def _integral_step_problem(ki: float, period: float) -> str | None:
    """Return why ``ki`` [1/s] over ``period`` [s] is no stable integral step, or None."""
    if ki * period < 1.0:
        return None
    return (f'force_ki * control_period must stay below 1 (the integral of the wrench '
            f'error), got {ki:g} 1/s * {period:g} s = {ki * period:g}')


@dataclass(frozen=True)
class FollowerGains:
    """Force-loop gains: proportional [1] and integral [1/s] on the wrench error."""

    kp: float = setting(0.8, 'proportional gain on the wrench error [1]', 0.0, 0.999,
                        read_only=False)
    ki: float = setting(2.0, 'integral gain on the wrench error [1/s]', 0.0, 1e5,
                        read_only=False,
                        relation=(('control_period',), _integral_step_problem))

    def __post_init__(self) -> None:
        """Refuse gains outside the stable range of a rigid grasp (see the module doc)."""
        if not (0.0 <= self.kp < 1.0 and self.ki >= 0.0):
            raise ValueError(f'follower gains need 0 <= kp < 1 and ki >= 0, got {self}')


@dataclass(frozen=True)
class FollowerOutput:
    """One step of the follower law."""

    torque: Vector            # command after the clamp [N m]
    torque_required: Vector   # before the clamp [N m]
    at_limit: NDArray[np.bool_]
    wrench_target: Vector     # F_d + dF1: the wrench to exert on the load (sensor frame)
    wrench_error: Vector      # F_f of Eq. 27 in this project's signs [N, N m]


class FollowerController:
    """Hold the grasp and exert a desired wrench on the load with the follower arm."""

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> FollowerController:
        """Return the law the follower's checked parameters describe (FOLLOWER_PARAMETERS).

        What the node and the twin both build: its own arm model (``follower_`` names), the
        control period as its step, its gains.
        """
        return cls(role_arm(values, 'follower'), float(values['control_period']),
                   settings_from(FollowerGains, values, 'force_'))

    def __init__(self, arm: ArmModel, dt: float, gains: FollowerGains | None = None) -> None:
        """Use ``arm``'s own model and limits; ``dt`` is the control period [s]."""
        self.arm = arm
        self.dt = dt
        self.gains = gains or FollowerGains()
        self._check_integral_step(self.gains)
        self._limit = arm.torque_limits
        self._lower = -self._limit
        self._integral = np.zeros(6)
        self._previous_qd: Vector | None = None

    def _check_integral_step(self, gains: FollowerGains) -> None:
        """Refuse an integral gain whose step ki * dt is not below 1."""
        if gains.ki * self.dt >= 1.0:
            raise ValueError(f'follower ki * dt must stay below 1, got {gains.ki * self.dt}')

    def set_gains(self, gains: FollowerGains) -> None:
        """Use ``gains`` from the next :meth:`update` on (ValueError: the old ones stay).

        The integral keeps the wrench it holds [N, N m]: a new ki only changes how fast
        it grows from then on, so the command does not jump with it.
        """
        self._check_integral_step(gains)
        self.gains = gains

    def reset(self) -> None:
        """Forget the integral and the velocity history (after a hold or a restart)."""
        self._integral = np.zeros(6)
        self._previous_qd = None

    def update(self, q: Vector, qd: Vector, sensor_wrench: Vector, desired_wrench: Vector,
               compensation_wrench: Vector, period: float | None = None) -> FollowerOutput:
        """Return the torques; all wrenches (6,) in the sensor frame [N, N m].

        :param period: the time since the step before [s] (default ``dt``): what the
            integral and the acceleration's backward difference span.
        """
        period = self.dt if period is None else period
        arm, gains, limit = self.arm, self.gains, self._limit
        target = desired_wrench + compensation_wrench            # Eq. 28
        error = target + sensor_wrench                           # Eq. 27: F_d + dF1 - w2
        self._integral = integral = self._integral + gains.ki * period * error
        command = target + gains.kp * error + integral
        previous = self._previous_qd
        qdd = np.zeros_like(qd) if previous is None else (qd - previous) / period
        self._previous_qd = np.array(qd, dtype=float)
        jacobian = arm.jacobian(q, arm.sensor_frame, 'local')
        required = arm.inverse_dynamics(q, qd, qdd) + jacobian.T @ command
        torque = np.minimum(np.maximum(required, self._lower), limit)
        return FollowerOutput(torque, required, np.abs(required) >= limit, target, error)


def hold_torque(arm: ArmModel, q: Vector, qd: Vector, q_hold: Vector,
                omega: float = 20.0) -> tuple[Vector, Vector]:
    """Return (torque, required) that hold ``q_hold``: the safe state of a controller.

    Computed torque on the arm's own model (gravity included) with a critically damped PD
    of bandwidth ``omega`` [rad/s]: T = B(q, qd, omega^2 (q_hold - q) - 2 omega qd),
    clamped at the arm's limits. A controller that lost an input it cannot do without
    commands this until the input returns.
    """
    qdd = omega ** 2 * (np.asarray(q_hold) - q) - 2.0 * omega * np.asarray(qd)
    required = arm.inverse_dynamics(q, qd, qdd)
    limit = arm.torque_limits
    return np.minimum(np.maximum(required, -limit), limit), required


FOLLOWER_PARAMETERS = role_arm_parameters('follower') + (
    GRAVITY_PARAMETER,) + setting_specs(FollowerGains, 'force_') + (
    control_period_parameter(),
    clock_mode_parameter(),
    ParameterSpec('wait_for_compensation', False,
                  'lockstep with a supervisor: answer state k only with the compensating '
                  'wrench of step k-1 in (deterministic runs) [bool]'),
    ParameterSpec('wrench_timeout', 0.5,
                  'a joint state without its wrist reading for this long (wall time): hold '
                  'position with gravity torques until readings return [s]', 1e-3, 1e3),
    ParameterSpec('compensation_timeout', 0.5,
                  'a compensating wrench older than this (wall time) falls back to zero [s]',
                  1e-3, 1e3),
)
