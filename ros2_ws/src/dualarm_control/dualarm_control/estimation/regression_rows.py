"""One sample's regression rows [W_i E | y_i]: differentiated, aligned, through the kinematics.

Per synchronised sample (one stamp: both arms' q and qd, both sensors' readings), over a
window of 2h+1 + m samples:

1. **Differentiation** (:mod:`~dualarm_control.estimation.differentiation`): the smoothed
   qd and the acceleration qdd of the window's centre, h samples late; q is taken raw.
2. **Alignment**: a reading stamped t belongs to the motion at t - ``wrench_delay``. The
   reading used with the window centred on t_c is the one stamped t_c + m dt,
   m = ceil(wrench_delay / dt); it goes with the motion at t_c + tau, tau = m dt -
   wrench_delay in [0, dt): the fitted quadratics give both arms' qd (and the follower's
   qdd) there, and q = q_c + tau (qd(0) + qd(tau)) / 2. With tau = 0 (a delay of whole
   samples) that is the centre itself.
3. **Kinematics** (Eqs. 3-6, 12-15): by pinocchio, from each arm's model, the follower's
   sensor frame: its angular velocity, angular acceleration and the classical acceleration
   of its origin, in its axes; gravity in its axes; and followerMleader (X of Eq. 5, r12 of
   Eq. 6) from both arms' placements.
4. **Regression** (Eqs. 7-8, 19): the arms' total wrench on the load [f; N] at the
   follower's sensor, and W_i. With ``estimate_bias``, six more unknowns: the constant
   offset b of that combined wrench (in the follower's frame the sensors' offsets sum to
   -(b2 + X b1), constant because X is), so y_i = [W_i E] [L; b].
"""

from __future__ import annotations

from collections.abc import Sequence
import struct

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dualarm_control.arm_model import ArmModel
from dualarm_control.estimation.differentiation import savitzky_golay_coefficients
from dualarm_control.estimation.estimate import Sample
from dualarm_control.estimation.estimator_settings import EstimatorSettings
from dualarm_control.estimation.regressor import (
    ACCELERATION_NONZEROS,
    REGRESSOR_NONZEROS,
    acceleration_entries,
    combined_wrench_values,
    regressor_entries,
)

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

_ZERO6 = np.zeros(6)
_LOCAL = pin.ReferenceFrame.LOCAL


class _SensorKinematics:
    """One arm's sensor frame by pinocchio, on a Data of its own: ArmModel's results, bare.

    The same algorithms as :class:`~dualarm_control.arm_model.ArmModel`'s ``frame_motion``,
    ``placement`` and ``frame_acceleration`` (so the same bits), without their frame look-up
    and argument conversion, and with only the sensor frame's placement updated.
    """

    def __init__(self, arm: ArmModel) -> None:
        """Take the arm's model (not its Data) and its sensor frame."""
        self._model = arm.model
        self._data = arm.model.createData()
        self._frame_id = arm.frame_id(arm.sensor_frame)

    def motion(self, q: Vector, qd: Vector, qdd: Vector) -> tuple[pin.SE3, Vector, Vector]:
        """Return worldMsensor, its twist and classical acceleration, both in its axes."""
        model, data, frame_id = self._model, self._data, self._frame_id
        pin.forwardKinematics(model, data, q, qd, qdd)
        return (pin.updateFramePlacement(model, data, frame_id),
                pin.getFrameVelocity(model, data, frame_id, _LOCAL).vector,
                pin.getFrameClassicalAcceleration(model, data, frame_id, _LOCAL).vector)

    def placement(self, q: Vector) -> pin.SE3:
        """Return worldMsensor."""
        pin.forwardKinematics(self._model, self._data, q)
        return pin.updateFramePlacement(self._model, self._data, self._frame_id)

    def acceleration(self, q: Vector, qdd: Vector) -> Vector:
        """Return the sensor's classical acceleration in its axes at rest (qd = 0)."""
        model, data, frame_id = self._model, self._data, self._frame_id
        pin.forwardKinematics(model, data, q, _ZERO6, qdd)
        return pin.getFrameClassicalAcceleration(model, data, frame_id, _LOCAL).vector


class RegressionRows:
    """The rows of a window's centre sample, from both arms' models and the settings."""

    def __init__(self, leader: ArmModel, follower: ArmModel,
                 settings: EstimatorSettings) -> None:
        """Use the arms' own models (bases placed in world, gravity set in the follower's)."""
        self.leader, self.follower, self.settings = leader, follower, settings
        self.unknowns = 16 if settings.estimate_bias else 10
        self._coefficients = savitzky_golay_coefficients(settings.filter_half_window,
                                                         settings.dt)
        # the reading m samples after the centre goes with the motion tau after it
        self.delay_samples = int(np.ceil(settings.wrench_delay / settings.dt - 1e-9))
        self._tau = self.delay_samples * settings.dt - settings.wrench_delay
        if self._tau > 1e-12:
            self._coefficients_at_tau = savitzky_golay_coefficients(
                settings.filter_half_window, settings.dt, self._tau)
        self._gravity = follower.gravity
        self._follower_kinematics = _SensorKinematics(follower)
        self._leader_kinematics = _SensorKinematics(leader)
        # the alternative differentiation (model_sensitivity): the window of h - 1 about the
        # same centre, at the same time, as rows over this window (zero at its ends)
        h = settings.filter_half_window
        self._alternative_slope = None
        if settings.model_sensitivity and h > 1:
            slope = savitzky_golay_coefficients(h - 1, settings.dt, self._tau)[1]
            self._alternative_slope = np.concatenate([[0.0], slope, [0.0]])
        self.width = self.unknowns + 1 + (10 if self.has_alternative else 0)
        # the block is made column by column (its transpose, row by row): E's columns
        # copied in, W_i's entries and then y_i's and D's written by struct, its pad bytes
        # the zeros between them
        p = self.unknowns
        self._transposed_template = np.zeros((self.width, 6))
        if settings.estimate_bias:
            self._transposed_template[10:16] = np.eye(6)
        self._pack_w = _packing(_transposed(REGRESSOR_NONZEROS), 60)
        self._pack_yd = _packing(np.concatenate(
            [np.arange(6), 6 + _transposed(ACCELERATION_NONZEROS)]
            if self.has_alternative else [np.arange(6)]), 6 * (self.width - p))
        self._yd_offset = 8 * 6 * p                          # bytes before y_i's column

    @property
    def has_alternative(self) -> bool:
        """Whether :meth:`row` gives D (model_sensitivity on, and a window of h - 1 >= 1)."""
        return self._alternative_slope is not None

    @property
    def window_length(self) -> int:
        """Return the samples a row needs: 2h+1 for the fit, m more for the reading."""
        return 2 * self.settings.filter_half_window + 1 + self.delay_samples

    def row(self, samples: Sequence[Sample]) -> tuple[Matrix, pin.SE3, Matrix | None]:
        """Return [W_i (E) y_i] (6, p + 1, unweighted), X and D for the window's centre.

        D (6, 10) is W's change with the alternative differentiation (None without one):
        its acceleration columns only, W being linear in the frame's accelerations.

        :param samples: the :attr:`window_length` newest samples, oldest first, at ``dt``.
        """
        window = list(samples)
        kinematic = window[:2 * self.settings.filter_half_window + 1]
        block, followerMleader = self.block(
            window, np.array([s.follower_qd for s in kinematic]))
        p = self.unknowns
        return (block[:, :p + 1], pin.SE3(followerMleader),
                block[:, p + 1:] if self.has_alternative else None)

    def block(self, samples: Sequence[Sample], follower_qd: Matrix
              ) -> tuple[Matrix, Matrix]:
        """Return [W_i (E) y_i | D] (6, :attr:`width`) and X (4, 4): :meth:`row`'s in one.

        The block is column-major (a transposed view), X homogeneous.

        :param samples: as for :meth:`row` (a list or a deque).
        :param follower_qd: (2h+1, n) the follower's qd of the first 2h+1 of them.
        """
        h = self.settings.filter_half_window
        centre = samples[h]
        measured = samples[h + self.delay_samples]
        value, slope = self._coefficients
        fqd, fqdd = value.dot(follower_qd), slope.dot(follower_qd)
        fq = np.asarray(centre.follower_q, dtype=np.float64)
        lq = np.asarray(centre.leader_q, dtype=np.float64)
        if self._tau > 1e-12:                   # the motion tau after the centre
            tau, (value_tau, _) = self._tau, self._coefficients_at_tau
            lqd_window = np.array([samples[k].leader_qd for k in range(2 * h + 1)])
            lq = lq + 0.5 * tau * (value @ lqd_window + value_tau @ lqd_window)
            value, slope = self._coefficients_at_tau
            centre_fqd, fqd, fqdd = fqd, value.dot(follower_qd), slope.dot(follower_qd)
            fq = fq + 0.5 * tau * (centre_fqd + fqd)
        placement, twist, acceleration = self._follower_kinematics.motion(fq, fqd, fqdd)
        followerMleader = placement.actInv(self._leader_kinematics.placement(lq)).homogeneous
        twist, (ax, ay, az, dx, dy, dz) = twist.tolist(), acceleration.tolist()
        entries = regressor_entries([ax, ay, az], twist[3:], [dx, dy, dz],
                                    placement.rotation.T.dot(self._gravity).tolist())
        values = combined_wrench_values(
            np.asarray(measured.leader_wrench, dtype=np.float64),
            np.asarray(measured.follower_wrench, dtype=np.float64).tolist(),
            followerMleader[:3, 3].tolist(), followerMleader[:3, :3])
        if self._alternative_slope is not None:
            change = self._alternative_slope.dot(follower_qd) - fqdd
            values += acceleration_entries(
                self._follower_kinematics.acceleration(fq, change).tolist())
        transposed = self._transposed_template.copy()
        self._pack_w.pack_into(transposed, 0, *entries)
        self._pack_yd.pack_into(transposed, self._yd_offset, *values)
        return transposed.T, followerMleader


def _transposed(nonzeros: NDArray[np.int64]) -> NDArray[np.int64]:
    """Return flat indices into a (6, 10) matrix as the same entries' in its transpose."""
    rows, columns = np.divmod(nonzeros, 10)
    return columns * 6 + rows


def _packing(positions: NDArray[np.int64], size: int) -> struct.Struct:
    """Return the struct writing doubles at increasing ``positions`` of ``size``, zeros between.

    Its arguments are the doubles in the order of ``positions``.
    """
    layout, previous = '=', -1
    for position in positions.tolist():
        gap = position - previous - 1
        if gap < 0:
            raise ValueError(f'positions must increase, got {position} after {previous}')
        layout += (f'{8 * gap}x' if gap else '') + 'd'
        previous = position
    return struct.Struct(layout + (f'{8 * (size - previous - 1)}x'
                                   if previous < size - 1 else ''))
