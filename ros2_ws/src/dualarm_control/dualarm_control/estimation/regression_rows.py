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

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dualarm_control.arm_model import ArmModel
from dualarm_control.estimation.differentiation import savitzky_golay_coefficients
from dualarm_control.estimation.estimate import Sample
from dualarm_control.estimation.estimator_settings import EstimatorSettings
from dualarm_control.estimation.regressor import (
    acceleration_regressor,
    combined_wrench,
    regressor,
)

Matrix = NDArray[np.float64]

_EYE6 = np.eye(6)
_ZERO6 = np.zeros(6)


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
        # the alternative differentiation (model_sensitivity): the window of h - 1 about the
        # same centre, at the same time, as rows over this window (zero at its ends)
        h = settings.filter_half_window
        self._alternative_slope = None
        if settings.model_sensitivity and h > 1:
            slope = savitzky_golay_coefficients(h - 1, settings.dt, self._tau)[1]
            self._alternative_slope = np.concatenate([[0.0], slope, [0.0]])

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
        h = self.settings.filter_half_window
        window = list(samples)
        centre = window[h]
        kinematic = window[:2 * h + 1]
        measured = window[h + self.delay_samples]
        value, slope = self._coefficients
        fqd_window = np.array([s.follower_qd for s in kinematic])
        fqd, fqdd = value @ fqd_window, slope @ fqd_window
        fq, lq = centre.follower_q, centre.leader_q
        if self._tau > 1e-12:                   # the motion tau after the centre
            tau, (value_tau, _) = self._tau, self._coefficients_at_tau
            lqd_window = np.array([s.leader_qd for s in kinematic])
            lq = lq + 0.5 * tau * (value @ lqd_window + value_tau @ lqd_window)
            value, slope = self._coefficients_at_tau
            centre_fqd, fqd, fqdd = fqd, value @ fqd_window, slope @ fqd_window
            fq = fq + 0.5 * tau * (centre_fqd + fqd)
        placement, twist, acceleration = self.follower.frame_motion(
            fq, fqd, fqdd, self.follower.sensor_frame)
        leader_placement = self.leader.placement(lq, self.leader.sensor_frame)
        followerMleader = placement.actInv(leader_placement)
        gravity = placement.rotation.T @ self._gravity
        augmented = np.empty((6, self.unknowns + 1))
        augmented[:, :10] = regressor(acceleration[:3], twist[3:], acceleration[3:], gravity)
        if self.settings.estimate_bias:
            augmented[:, 10:16] = _EYE6
        augmented[:, -1] = combined_wrench(measured.leader_wrench, measured.follower_wrench,
                                           followerMleader.translation,
                                           followerMleader.rotation)
        delta = None
        if self._alternative_slope is not None:
            change = self._alternative_slope @ fqd_window - fqdd
            delta = acceleration_regressor(self.follower.frame_acceleration(
                fq, _ZERO6, change, self.follower.sensor_frame, 'local'))
        return augmented, followerMleader, delta
