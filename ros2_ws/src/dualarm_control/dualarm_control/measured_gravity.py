"""The load's weight from the two wrist sensors, fast: what the leader lacks before an estimate.

Beyond the paper. The leader's model has no load, so with gravity its error is zero only
when something carries the load's weight for it; Strategy 2 asks the follower for all of it
(its error integral) and the follower meets its capacity, Strategy 1 waits for its estimate
(about 1-2 s). The two wrists measure what the arms exert on the load, F0 = w1 + w2
(world axes, about the world origin). Held still, the load needs its weight:

    f = -m g,      n = c x f = p1 x (-m g) + g x (R1 h),      h = m c1,

with c = p1 + R1 c1 its centre of mass, c1 in the leader's sensor frame (p1, R1 its
placement). That is linear in theta = (m, h): F_static = A(p1, R1) theta with A (6, 4).
:class:`MeasuredGravity` fits theta to the measured F0 by least squares weighted
exponentially over ``time_constant`` and returns A theta at the present pose: the static
wrench the load needs now, which the supervisor shares between the arms (the follower
``share`` of it by force control, the leader the rest by feed-forward).

Why the weight and not F0 itself (the baseline ``wrench_feedforward``): F0 holds the
load's inertial reaction to the arms' own pushes, which fed back diverged on the paper's
panel unless low-passed so much that a lift-off lagged (docs/strategies.md). The static
model takes from F0 only what fits a weight: the inertial part enters theta weighted by
a.g / |g|^2, small where the path's accelerations are small against g, and without gravity
there is nothing to fit (A = 0) and nothing is fed forward. h along g is not seen at one
pose, but neither is its moment: A theta is determined where theta is not (the ridge
keeps the solve defined).

The weight enters from zero as 1 - exp(-t / time_constant), the share of the fit's
weighting that data fill, whatever the periods: fed at once, a load held from t = 0 jolted
the leader (the estimation scenario's joint 5 by 31 rad/s^2 at 2 ms: the first samples'
fit, its acceleration term the start's own jerk), and the estimator averaged those rows in
(its Izz 5 std off in every converged estimate).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

Vector = NDArray[np.float64]
_RIDGE = 1e-9


def static_regressor(gravity: Vector, worldMsensor: pin.SE3) -> NDArray[np.float64]:
    """Return A (6, 4): the static wrench [f; n about the world origin] = A (m, h)."""
    g = np.asarray(gravity, dtype=float)
    p1, rotation = worldMsensor.translation, worldMsensor.rotation
    regressor = np.zeros((6, 4))
    regressor[:3, 0] = -g
    regressor[3:, 0] = -np.cross(p1, g)
    regressor[3:, 1:] = pin.skew(g) @ rotation
    return regressor


class MeasuredGravity:
    """Fit the load's weight to the measured wrenches; return its wrench at the pose now."""

    def __init__(self, gravity: Vector, time_constant: float) -> None:
        """``gravity`` world [m/s^2]; ``time_constant`` of the weighting [s] (> 0)."""
        if not time_constant > 0:
            raise ValueError(f'the time constant must be > 0 s, got {time_constant}')
        self.gravity = np.asarray(gravity, dtype=float)
        self.time_constant = float(time_constant)
        self.reset()

    def reset(self) -> None:
        """Forget every sample."""
        self._normal = np.zeros((4, 4))
        self._rhs = np.zeros(4)
        self._fraction = 0.0        # 1 - exp(-t / time_constant): how much of it is fed

    @property
    def active(self) -> bool:
        """Whether there is a gravity to fit (without one nothing is fed forward)."""
        return bool(np.any(self.gravity))

    def update(self, measured: Vector, worldMsensor: pin.SE3, period: float,
               acceleration: Vector | None = None) -> Vector:
        """Take one step's F0 (6,) and the leader sensor's placement; return A theta (6,).

        ``acceleration``: the sensor origin's linear acceleration (world axes) [m/s^2] when
        the step measured it. The load then needs f = m (a - g) and its moment: the fit's
        regressor has g - a for g, so what the arms push beyond the weight (their feedback
        accelerating the load) is seen as acceleration, not as weight. What is returned is
        the weight alone, A(g) theta.
        """
        if not self.active:
            return np.zeros(6)
        regressor = static_regressor(self.gravity, worldMsensor)
        fitted = regressor if acceleration is None else static_regressor(
            self.gravity - np.asarray(acceleration, dtype=float), worldMsensor)
        keep = math.exp(-period / self.time_constant)
        self._normal = keep * self._normal + fitted.T @ fitted
        self._rhs = keep * self._rhs + fitted.T @ np.asarray(measured, dtype=float)
        self._fraction = keep * self._fraction + (1.0 - keep)
        scale = max(float(np.trace(self._normal)), 1.0)
        theta = np.linalg.solve(self._normal + _RIDGE * scale * np.eye(4), self._rhs)
        return self._fraction * (regressor @ theta)
