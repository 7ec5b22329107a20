"""The leader's position control (Eqs. 23-24, 30-31), with no knowledge of the load.

The law is computed torque on the leader's own model plus PD feedback:

    T1 = B1(q, qd, qdd_d + Kp (q_d - q) + Kd (qd_d - qd)),     B1 of Eq. 30,

clamped at the joints' torque limits. The load enters only through the wrist, as the
disturbance J1^T F1 of Eq. 31, which the feedback rejects while no joint saturates.

Strategy 1 (the load known): the supervisor hands the leader its share F1 of the load's
wrench (the wrench the leader exerts on the load, at its sensor origin, sensor axes), and
the law feeds it forward as Eq. 31 reads in this project's signs, T1 = B1 + J1^T F1, with
J1 the sensor frame's LOCAL Jacobian: the feedback then only corrects what the estimate
and the split miss.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import math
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
from dualarm_control.trajectory import (
    EXCITATION_AMPLITUDES,
    EXCITATION_FREQUENCIES,
    EXCITATION_PHASES,
    PAPER_Q_F_DEG,
    PAPER_Q_I_DEG,
    PAPER_QDD,
    JointSample,
)

Vector = NDArray[np.float64]


@dataclass(frozen=True)
class LeaderGains:
    """Computed-torque gains, the same for every joint: Kp = omega^2, Kd = 2 zeta omega.

    The gains act on the leader's own model, which lacks the load and the follower: on a
    chain of inertia M where the model has M1 the loop runs at omega sqrt(M1 / M) with
    damping zeta sqrt(M1 / M). zeta = 3 keeps it damped (critically at M = 9 M1) while it
    carries the unknown load, and that damping is what lets the cell take real timing: a
    command late by a control period or more (see docs/realtime.md). With zeta = 1 the
    chain rang at about 10 Hz; under the five-process graph's timing at 250 Hz it diverged
    (lift_and_carry, heavy_gravity), and a 0.5 kg bar diverged at 4 ms even in lockstep.

    :ivar omega: closed-loop natural frequency [rad/s]; :ivar zeta: damping ratio [1].
    """

    omega: float = setting(60.0, 'closed-loop natural frequency [rad/s]', 1e-3, 1e4,
                           read_only=False)
    zeta: float = setting(3.0, 'closed-loop damping ratio [1]', 1e-3, 10.0, read_only=False)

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

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> LeaderController:
        """Return the law the leader's checked parameters describe (LEADER_PARAMETERS).

        What the node and the twin both build: its own arm model (``leader_`` names), its
        gains omega and zeta.
        """
        return cls(role_arm(values, 'leader'), settings_from(LeaderGains, values))

    def __init__(self, arm: ArmModel, gains: LeaderGains | None = None) -> None:
        """Use ``arm``'s own model (no load) and torque limits."""
        self.arm = arm
        self.gains = gains or LeaderGains()
        self._kp = self.gains.omega ** 2
        self._kd = 2.0 * self.gains.zeta * self.gains.omega
        self._limit = arm.torque_limits
        self._lower = -self._limit

    def update(self, q: Vector, qd: Vector, desired: JointSample,
               feedforward_wrench: Vector | None = None) -> LeaderOutput:
        """Return the torques for the measured (q, qd) and the desired sample.

        :param feedforward_wrench: (6,) F1, the leader's share of the load (on the load, at
            the sensor origin, sensor axes) [N, N m]; None: no feed-forward.
        """
        arm, limit = self.arm, self._limit
        qdd_command = desired.qdd + self._kp * (desired.q - q) + self._kd * (desired.qd - qd)
        required = arm.inverse_dynamics(q, qd, qdd_command)
        if feedforward_wrench is not None:
            jacobian = arm.jacobian(q, arm.sensor_frame, 'local')
            required = required + jacobian.T @ feedforward_wrench
        torque = np.minimum(np.maximum(required, self._lower), limit)
        error = arm.translation(q) - arm.translation(desired.q)
        return LeaderOutput(torque, required, joints_at_limit(required, limit), error,
                            position_error_norm(error))


def joints_at_limit(required: Vector, limit: Vector) -> NDArray[np.bool_]:
    """Eq. 23: which joints need more torque than they can give, |T1_j| >= T1max_j."""
    return np.abs(required) >= limit


def position_error_norm(error: Vector) -> float:
    """Eq. 24: eps = |x1 - x1d|, the end effector's position error [m]."""
    error = np.asarray(error, dtype=float)
    return math.sqrt(error.dot(error))      # np.linalg.norm's own sum and root


DELTA_PAPER = 0.004 * 0.0254   # the paper's bound: 0.004 in = 1.016e-4 m (PUMA 560 precision)

LEADER_PARAMETERS = role_arm_parameters('leader') + (
    GRAVITY_PARAMETER,) + setting_specs(LeaderGains) + (
    ParameterSpec('position_error_bound', DELTA_PAPER,
                  'delta: bound of the end-effector position error eps [m]', 1e-9, 1.0,
                  read_only=False),
    ParameterSpec('trajectory', 'paper',
                  "'paper' (Eqs. 47-48, decelerating into the bounds of Eq. 47 and holding), "
                  "'paper_printed' (Eqs. 47-50 as printed: a velocity step at the bounds), "
                  "'spline' (spline_times, spline_positions), 'hold', 'excitation' "
                  "(excitation_*, about q_i), 'excitation_then_paper' or 'fourier' "
                  '(fourier_*, about q_i: a designed identification path)',
                  choices=('paper', 'paper_printed', 'spline', 'hold', 'excitation',
                           'excitation_then_paper', 'fourier')),
    ParameterSpec('trajectory_start', 0.0, 'time the trajectory starts [s]', 0.0, 1e9),
    ParameterSpec('q_i', np.deg2rad(PAPER_Q_I_DEG).tolist(),
                  'paper trajectory: start, and the pose held by hold [rad]'),
    ParameterSpec('q_f', np.deg2rad(PAPER_Q_F_DEG).tolist(),
                  'paper trajectory: the bounds the joints stop at [rad]'),
    ParameterSpec('qdd', list(PAPER_QDD), 'paper trajectory: joint accelerations [rad/s^2]'),
    ParameterSpec('spline_times', [], 'spline knots [s]'),
    ParameterSpec('spline_positions', [], 'spline knot positions, row by row [rad]'),
    ParameterSpec('excitation_amplitudes', list(EXCITATION_AMPLITUDES),
                  'excitation: amplitude per joint [rad]'),
    ParameterSpec('excitation_frequencies', list(EXCITATION_FREQUENCIES),
                  'excitation: frequency per joint [Hz]', 0.0, 10.0),
    ParameterSpec('excitation_phases', list(EXCITATION_PHASES),
                  'excitation: phase per joint [rad]'),
    ParameterSpec('excitation_duration', 10.0, 'excitation: how long [s]', 1e-3, 1e4),
    ParameterSpec('excitation_ramp', 1.0, 'excitation: fade in and out over [s]', 1e-3, 1e3),
    ParameterSpec('fourier_sine', [],
                  'fourier: sine coefficients a_jk, K per joint, joint by joint [rad]; '
                  "empty: the package's optimised design (config/fourier_excitation.yaml)"),
    ParameterSpec('fourier_cosine', [],
                  'fourier: cosine coefficients b_jk, as fourier_sine [rad]'),
    ParameterSpec('fourier_base_frequency', 0.0,
                  "fourier: base frequency f_f [Hz]; 0: the design's (with empty "
                  'coefficients)', 0.0, 100.0),
    ParameterSpec('fourier_duration', 10.0,
                  'fourier: how long, a whole number of periods 1 / f_f [s]', 1e-3, 1e4),
    control_period_parameter(),
    clock_mode_parameter(),
    ParameterSpec('wait_for_feedforward', False,
                  "lockstep with a supervisor: answer state k only with the supervisor's "
                  'feed-forward wrench of step k-1 in (deterministic runs) [bool]'),
    ParameterSpec('feedforward_timeout', 0.5,
                  'a feed-forward wrench older than this (wall time) falls back to zero [s]',
                  1e-3, 1e3),
)
