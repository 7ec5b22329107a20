"""Force compensation, Section 3 of the seed paper (Eqs. 23-46): Strategy 2.

When the leader cannot carry its share (a joint at its limit, Eq. 23, and the position
error eps past delta, Eq. 24), the supervisor asks the follower to take over part of the
load: a compensating joint torque dT1 of the leader (Eqs. 25, 42-46) becomes a wrench
(Eq. 26) that the follower adds to its own (Eq. 28), so that the leader's becomes
F1' = F1 - dF1 (Eq. 29) and its torque T1' = T1 + dT1 (Eq. 41).

Frames and signs (chosen where the paper is loose; each function says which it uses):

- J1 is the leader's end-effector Jacobian in world axes at the end-effector origin
  (pinocchio LOCAL_WORLD_ALIGNED); wrenches are [f; tau] in world axes about that point.
- Eq. 30 reads D qdd + H qd + G = T + J^T F, F the wrench *on* the arm. So Eq. 31,
  T1 = B1 - J1^T F1, has F1 = the object's wrench on the leader. A wrench dW that the
  follower adds *on the object* shifts the object's wrench on the leader by +dW and the
  leader's torque by -J1^T dW. To change the leader's torque by dT1 (Eq. 41) the follower
  must therefore add dW = -(J1^T)^-1 dT1: :func:`follower_wrench_from_torque`. (The paper's
  Eq. 26, dF1 = (J1^T)^-1 dT1, is the same wrench as seen by the leader.)
- eps as a vector is x1d - x1 (from the leader's end effector to where it should be), and
  kp [N/m] turns it into the force the leader lacks (Eq. 25).
- F0's direction (Eqs. 35-37): the object's planned wrench is m (xddot - g) and
  I wdot + w x I w; with m and I unknown the direction used is [xddot_d - g; wdot_d],
  normalised. When the object neither accelerates nor feels gravity, the planned
  velocity's direction is used; when it also rests, no direction exists and b1 = 0
  (everything of B1' counts as orthogonal).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

from dualarm_control.lean_linalg import solve

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
TINY = 1e-12


def overloaded(at_limit: NDArray[np.bool_], error_norm: float, bound: float) -> bool:
    """Eqs. 23-24: the leader is overloaded when eps > delta or a joint is at its limit."""
    return bool(error_norm > bound or np.any(at_limit))


@dataclass
class OverloadDetector:
    """Eqs. 23-24 with hysteresis, so that compensation does not chatter at the bound.

    It turns on when eps > delta or a joint is at its limit, and off only after eps stayed
    below ``release_fraction`` * delta with no joint at its limit for ``release_steps``.
    """

    bound: float
    release_fraction: float = 0.5
    release_steps: int = 50
    active: bool = False
    _calm: int = 0

    def update(self, at_limit: NDArray[np.bool_], error_norm: float) -> bool:
        """Return whether compensation is active after this step."""
        if overloaded(at_limit, error_norm, self.bound):
            self.active, self._calm = True, 0
        elif self.active:
            calm = error_norm < self.release_fraction * self.bound
            self._calm = self._calm + 1 if calm else 0
            if self._calm >= self.release_steps:
                self.active, self._calm = False, 0
        return self.active


def torque_correction_norm(jacobian: Matrix, error: Vector, kp: float) -> float:
    """Eq. 25: |dT1| = |J1^T kp eps|, eps = x1d - x1 (3,) [m], kp [N/m] -> [N m]."""
    wrench = np.concatenate([kp * np.asarray(error, dtype=float), np.zeros(3)])
    return float(np.linalg.norm(jacobian.T @ wrench))


def modified_dynamics(b1: Vector, jacobian: Matrix, follower_wrench: Vector) -> Vector:
    """Eq. 39: B1' = B1 + J1^T F2, in this project's signs B1' = B1 - J1^T w2 [N m].

    With T1 = B1 + J1^T w1 (the leader supplies its wrench w1 on the object) and
    w1 + w2 = F0 (Eq. 34, both shares moved to the leader's end effector), T1 =
    (B1 - J1^T w2) + J1^T F0: the paper's F2 is -w2. ``follower_wrench`` is w2, the
    follower's wrench on the object, world axes about the leader's end effector (6,).
    """
    return np.asarray(b1, dtype=float) - jacobian.T @ np.asarray(follower_wrench, dtype=float)


def motion_direction(acceleration: Vector, velocity: Vector, gravity: Vector) -> Vector | None:
    """Eqs. 35-36: F_ou, the unit direction of the object's planned wrench F0 (6,) or None.

    ``acceleration`` and ``velocity`` are the planned [linear; angular] (6,) of the
    end effector, world axes; ``gravity`` (3,) [m/s^2]. See the module doc.
    """
    direction = np.concatenate([np.asarray(acceleration[:3]) - np.asarray(gravity),
                                np.asarray(acceleration[3:])])
    if np.linalg.norm(direction) < TINY:
        direction = np.asarray(velocity, dtype=float)
    norm = np.linalg.norm(direction)
    return direction / norm if norm > TINY else None


def torque_direction(jacobian: Matrix, direction: Vector | None) -> Vector | None:
    """Eqs. 36-37: (J1^T F_ou)_u, the unit torque direction of the object's motion."""
    if direction is None:
        return None
    torque = jacobian.T @ direction
    norm = np.linalg.norm(torque)
    return torque / norm if norm > TINY else None


@dataclass(frozen=True)
class TorqueSplit:
    """Eq. 42: B1' = b1 (J1^T F_ou)_u + b2 (J1^T F_x)_u."""

    b1: float                 # [N m]
    b2: float                 # [N m], signed by the orientation of v
    u: Vector | None          # (J1^T F_ou)_u
    v: Vector | None          # (J1^T F_x)_u, orthonormal to u; None if B1' lies along u


def split_torque(b1_prime: Vector, u: Vector | None,
                 previous_v: Vector | None = None) -> TorqueSplit:
    """Eq. 42: split B1' along u and along its orthonormal v.

    The paper defines v = (B1' - b1 u) / b2 with b2 = |B1' - b1 u|, so b2 >= 0. To keep v
    from flipping from one step to the next, v is turned to agree with ``previous_v`` when
    given; b2 = B1' . v is then negative when it was turned. Eq. 46 gives the same dT1
    either way.
    """
    b1_prime = np.asarray(b1_prime, dtype=float)
    b1 = float(b1_prime @ u) if u is not None else 0.0
    rest = b1_prime - (b1 * u if u is not None else 0.0)
    norm = np.linalg.norm(rest)
    if norm < TINY:
        return TorqueSplit(b1, 0.0, u, None)
    v = rest / norm
    if previous_v is not None and v @ previous_v < 0:
        v = -v
    return TorqueSplit(b1, float(b1_prime @ v), u, v)


def compensating_torque(split: TorqueSplit, magnitude: float) -> Vector | None:
    """Eqs. 43-46: dT1 = K1 u + K2 v, K1 = 0, K2 = -sign(b2) |dT1|.

    The compensation works against the part of B1' that does not move the object.
    Returns None when there is no such part (B1' along u).
    """
    if split.v is None:
        return None
    return -np.sign(split.b2) * magnitude * split.v


def damped_transpose_inverse(jacobian: Matrix, torque: Vector, damping: float) -> Vector:
    """Eq. 26's (J1^T)^-1 dT1, damped: J1 (J1^T J1 + lambda^2 E)^-1 dT1.

    Damped least squares: the exact inverse where J1 is well conditioned, bounded near a
    singularity (lambda [m] is the scale below which a singular value is damped).
    """
    n = jacobian.shape[1]
    return jacobian @ np.linalg.solve(jacobian.T @ jacobian + damping ** 2 * np.eye(n),
                                      torque)


def follower_wrench_from_torque(jacobian: Matrix, torque: Vector, damping: float) -> Vector:
    """Return the wrench the follower adds on the object to change the leader torque by dT1.

    dW = -(J1^T)^-1 dT1 (see the module doc); the paper's dF1 of Eq. 26 is -dW. Then the
    follower's wrench on the object is F2' = F2 + dW (Eq. 28) and the leader's share
    F1' = F1 - dW (Eq. 29), in the sense of shares of F0 (Eq. 34).
    """
    return -damped_transpose_inverse(jacobian, torque, damping)


_NO_SPLIT = TorqueSplit(0.0, 0.0, None, None)      # SaturationCompensation splits nothing


@dataclass(frozen=True)
class CompensationResult:
    """One step of the supervisor's law."""

    active: bool
    torque_correction_norm: float   # |dT1| of Eq. 25 [N m]
    torque_correction: Vector       # dT1 of Eq. 46 [N m] (zeros when inactive)
    split: TorqueSplit
    follower_wrench: Vector         # dW on the object, world axes at the leader's EE (6,)


@dataclass
class ForceCompensation:
    """Eqs. 23-46 for one step: what the follower should add, from the leader's state.

    :param kp: Eq. 25's gain [N/m]; :param damping: of Eq. 26's inverse [m].
    """

    bound: float
    kp: float = 2.0e4
    damping: float = 0.05
    release_fraction: float = 0.5
    release_steps: int = 50

    def __post_init__(self) -> None:
        """Check the settings and start inactive."""
        if not (self.bound > 0 and self.kp >= 0 and self.damping >= 0):
            raise ValueError(f'need bound > 0, kp >= 0, damping >= 0, got {self}')
        self.detector = OverloadDetector(self.bound, self.release_fraction,
                                         self.release_steps)
        self._previous_v: Vector | None = None

    def update(self, jacobian: Matrix, error: Vector, at_limit: NDArray[np.bool_],
               b1: Vector, follower_wrench: Vector, planned_acceleration: Vector,
               planned_velocity: Vector, gravity: Vector) -> CompensationResult:
        """Return the compensation for one step (see each equation's function)."""
        error_norm = float(np.linalg.norm(error))
        active = self.detector.update(at_limit, error_norm)
        b1_prime = modified_dynamics(b1, jacobian, follower_wrench)
        u = torque_direction(jacobian, motion_direction(planned_acceleration,
                                                        planned_velocity, gravity))
        split = split_torque(b1_prime, u, self._previous_v)
        if split.v is not None:
            self._previous_v = split.v
        magnitude = torque_correction_norm(jacobian, error, self.kp)
        n = jacobian.shape[1]
        torque = compensating_torque(split, magnitude) if active else None
        if torque is None:
            return CompensationResult(active, magnitude if active else 0.0, np.zeros(n),
                                      split, np.zeros(6))
        return CompensationResult(active, magnitude, torque, split,
                                  follower_wrench_from_torque(jacobian, torque, self.damping))


@dataclass
class SaturationCompensation:
    """Strategy 2 beyond the paper: the follower takes over what the leader lacks.

    As printed (:class:`ForceCompensation`), dT1 works against B1' off the direction of
    motion; in a closed loop that part is the leader's own dynamics, not what saturates it
    (measured: joint 6 of the paper's scenario still asks for 5.9 N m). Here the same
    quantities steer it, integrated so that it holds once it has worked:

    - the excess of every joint over ``margin`` times its limit (Eq. 23 made a measure) is
      integrated at ``excess_rate`` [1/s] into dT1, mapped by Eq. 26's damped inverse;
    - the position error is integrated as a force, ``error_gain`` [N/(m s)]: Eq. 25's
      J1^T kp eps read as "the force the leader lacks", its integral so that the error
      goes to zero rather than being held at the bound.

    Both integrate only while compensation is active (Eqs. 23-24 with hysteresis) and hold
    when it is released, so that releasing does not bring the overload back.

    Defaults from the paper's scenario in the closed loop (5, 8 and 12 kg panels): an
    error gain of 2e6 N/(m s) diverges for every load, 1e6 holds 8 kg at 0.95 of the limits;
    5e5 keeps a 4x margin and holds 8 kg at 0.94 (release after 1 s calm; after 50 ms the
    overload came back at the end of the path).
    """

    bound: float
    dt: float
    margin: float = 0.9
    excess_rate: float = 50.0
    error_gain: float = 5.0e5
    damping: float = 0.05
    release_fraction: float = 0.5
    release_steps: int = 1000

    def __post_init__(self) -> None:
        """Check the settings and start inactive with nothing integrated."""
        if not (self.bound > 0 and 0 < self.margin <= 1 and self.excess_rate >= 0
                and self.error_gain >= 0 and self.damping >= 0 and self.dt > 0):
            raise ValueError(f'invalid saturation compensation settings: {self}')
        if self.excess_rate * self.dt >= 1.0:
            raise ValueError('excess_rate * dt must stay below 1')
        self.detector = OverloadDetector(self.bound, self.release_fraction,
                                         self.release_steps)
        self._torque: Vector | None = None
        self._force = np.zeros(3)
        self._ridge: Matrix | None = None       # damping^2 E of Eq. 26's damped inverse
        self._ridge_damping = self.damping

    def update(self, jacobian: Matrix, error: Vector, torque_required: Vector,
               limit: Vector, capacity=None, period: float | None = None
               ) -> CompensationResult:
        """Return the compensation for one step; ``error`` is x1d - x1 (3,) [m].

        :param capacity: None, or a function of the wrench (6,) that returns the largest
            scale s in [0, 1] of it that the follower can exert within its limits
            (:func:`follower_capacity`). The integrated state is scaled by s too
            (back-calculation anti-windup): what the follower cannot give is not asked of
            it and does not pile up while it cannot.
        :param period: the time since the step before [s] (default ``dt``), what the
            integrals advance by; ``excess_rate * period`` stays below 1 (capped).
        """
        period = self.dt if period is None else period
        n = jacobian.shape[1]
        if self._torque is None:
            self._torque = np.zeros(n)
        required = np.asarray(torque_required, dtype=float)
        magnitude = np.abs(required)
        error = np.asarray(error, dtype=float)
        active = self.detector.update(magnitude >= limit, math.sqrt(error.dot(error)))
        if active:
            excess = np.sign(required) * np.maximum(magnitude - self.margin * limit, 0.0)
            self._torque = self._torque - min(self.excess_rate * period, 0.999) * excess
            self._force = self._force + self.error_gain * period * error
        ridge = self._ridge
        if ridge is None or ridge.shape[0] != n or self._ridge_damping != self.damping:
            ridge = self._ridge = self.damping ** 2 * np.eye(n)
            self._ridge_damping = self.damping
        force = np.zeros(6)
        force[:3] = self._force
        wrench = -(jacobian @ solve(jacobian.T @ jacobian + ridge, self._torque)) + force
        if capacity is not None:
            scale = float(capacity(wrench))
            if scale < 1.0:
                self._torque, self._force = scale * self._torque, scale * self._force
                wrench = scale * wrench
        torque = -jacobian.T @ wrench                 # what it does to the leader (Eq. 41)
        return CompensationResult(active, math.sqrt(torque.dot(torque)), torque, _NO_SPLIT,
                                  wrench)

    def reset(self) -> None:
        """Drop what was integrated (a new load, or the strategy switched)."""
        self._torque = None
        self._force = np.zeros(3)
        self.detector = OverloadDetector(self.bound, self.release_fraction,
                                         self.release_steps)


def follower_capacity(bias: Vector, jacobian_t: Matrix, limit: Vector, margin: float):
    """Return the capacity function of :meth:`SaturationCompensation.update` for a follower.

    The follower's torque for a wrench w it adds is T(s) = bias + s (jacobian_t @ w), affine
    in the scale s: the largest s in [0, 1] with |T_j(s)| <= margin limit_j for every joint
    (0 when the bias alone is past it on a joint that w would push further).

    :param bias: (n,) the follower's torque without w (its dynamics and its other wrench).
    :param jacobian_t: (n, 6) maps w (the compensation's wrench, in its frame and point) to
        the follower's joint torques.
    """
    bound = margin * np.asarray(limit, dtype=float)
    bias = np.asarray(bias, dtype=float)

    bias_values, bound_values = bias.tolist(), bound.tolist()

    def capacity(wrench: Vector) -> float:
        scale = 1.0
        for b, d, m in zip(bias_values, (jacobian_t @ wrench).tolist(), bound_values,
                           strict=True):
            if d > TINY:
                scale = min(scale, max((m - b) / d, 0.0))
            elif d < -TINY:
                scale = min(scale, max((-m - b) / d, 0.0))
        return scale

    return capacity
