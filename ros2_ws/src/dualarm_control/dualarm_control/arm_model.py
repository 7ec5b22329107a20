"""One serial arm of the cell as a pinocchio model: kinematics and the dynamics of Eq. 30.

The arm is loaded by :mod:`dualarm_control.arm_description` (the project's PUMA 560 URDF
and drive data, any URDF, example-robot-data by name); pinocchio does the work, this module
wraps it.

Frames and conventions (the hardware contract, docs/hardware.md):

- The model's root is the cell's ``world`` frame: ``base_placement`` puts the arm's base in
  it, and ``gravity`` is a vector in it ([0, 0, -9.81] m/s^2 by default).
- Every joint and frame name carries the arm's prefix (``leader_joint_1``, ...), so that two
  arms can live in one graph and in one pinocchio model.
- :meth:`ArmModel.jacobian` returns the 6 x nv frame Jacobian mapping joint velocities to the
  twist [v; w] of the named frame, at that frame's origin; ``reference='world'`` expresses it
  in the axes of ``world`` (pinocchio's LOCAL_WORLD_ALIGNED), ``reference='local'`` in the
  frame's own axes (pinocchio's LOCAL).
- :meth:`ArmModel.inverse_dynamics` is B(q, qd, qdd) of Eq. 30, the left side
  D(q) qdd + H(q, qd) qd + G(q), with the drives' armature G^2 Jm added to D.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Reference = Literal['world', 'local']

STANDARD_GRAVITY = np.array([0.0, 0.0, -9.81])

_REFERENCE_FRAMES = {
    'world': pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
    'local': pin.ReferenceFrame.LOCAL,
}


@dataclass(frozen=True)
class DriveData:
    """Drive data of an arm that a URDF cannot hold (``urdf/puma560.yaml``).

    Arrays are per joint, in the order of ``joint_names`` (unprefixed).
    """

    joint_names: tuple[str, ...]
    motor_inertia: Vector           # Jm, motor side [kg m^2]
    gear_ratio: Vector              # G, motor angle / joint angle [1]
    max_torque: Vector              # joint side [N m]
    viscous_friction_motor: Vector  # motor side [N m s/rad]
    coulomb_friction_motor: Matrix  # (n, 2) motor side, (positive, negative) direction [N m]
    poses: dict[str, Vector]        # named joint poses [rad]

    @property
    def armature(self) -> Vector:
        """Return the joint-side armature G^2 Jm [kg m^2]."""
        return self.gear_ratio ** 2 * self.motor_inertia


def _array(values: Sequence[float] | Vector) -> Vector:
    """Return ``values`` as a float64 ndarray (pinocchio takes no lists)."""
    return np.asarray(values, dtype=np.float64)


class ArmModel:
    """One arm: a pinocchio model, its data, and the cell's end-effector and sensor frames."""

    def __init__(self, model: pin.Model, ee_frame: str, sensor_frame: str | None = None,
                 drive: DriveData | None = None) -> None:
        """Wrap ``model``; frame names are the model's (already prefixed) names."""
        self.model = model
        self.data = model.createData()
        self.drive = drive
        self.ee_frame = ee_frame
        self.sensor_frame = sensor_frame or ee_frame
        self._ee_frame_id = self.frame_id(self.ee_frame)
        self._sensor_frame_id = self.frame_id(self.sensor_frame)
        # read once: the nodes check every message's names against them
        self._joint_names = tuple(model.names)[1:]
        self._rest = np.zeros(model.nv)           # qdd = 0 of frame_drift
        self._rest.flags.writeable = False

    # --- description -------------------------------------------------------------------
    @property
    def nq(self) -> int:
        """Return the number of configuration variables."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Return the number of joint velocities (and torques)."""
        return self.model.nv

    @property
    def joint_names(self) -> list[str]:
        """Return the (prefixed) names of the actuated joints, in model order (a new list)."""
        return list(self._joint_names)

    @property
    def torque_limits(self) -> Vector:
        """Return each joint's maximum torque [N m]."""
        return np.array(self.model.effortLimit, dtype=float)

    @property
    def position_limits(self) -> tuple[Vector, Vector]:
        """Return the lower and upper joint limits [rad]."""
        return (np.array(self.model.lowerPositionLimit, dtype=float),
                np.array(self.model.upperPositionLimit, dtype=float))

    @property
    def armature(self) -> Vector:
        """Return the joint-side armature used by the dynamics [kg m^2]."""
        return np.array(self.model.armature, dtype=float)

    @property
    def gravity(self) -> Vector:
        """Return the gravity vector in ``world`` [m/s^2]."""
        return np.array(self.model.gravity.linear, dtype=float)

    def set_gravity(self, gravity: Sequence[float]) -> None:
        """Set the gravity vector in ``world`` [m/s^2]; zeros turn gravity off."""
        self.model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))

    def frame_id(self, name: str) -> int:
        """Return the id of a frame, with an error that lists the frames if it is absent."""
        if not self.model.existFrame(name):
            names = ', '.join(f.name for f in self.model.frames)
            raise KeyError(f'frame {name!r} is not in model {self.model.name!r} ({names})')
        return self.model.getFrameId(name)

    def _frame(self, frame: str | None) -> int:
        if frame is None or frame == self.ee_frame:
            return self._ee_frame_id
        return self._sensor_frame_id if frame == self.sensor_frame else self.frame_id(frame)

    # --- kinematics --------------------------------------------------------------------
    def placement(self, q: Vector, frame: str | None = None) -> pin.SE3:
        """Return worldMframe, the placement of ``frame`` (default: end effector) in world."""
        frame_id = self._frame(frame)
        pin.framesForwardKinematics(self.model, self.data, _array(q))
        return pin.SE3(self.data.oMf[frame_id])

    def translation(self, q: Vector, frame: str | None = None) -> Vector:
        """Return the frame's origin in world (3,) [m]: ``placement(q, frame).translation``.

        The same numbers from one forward-kinematics pass and the one frame's placement (not
        every frame's), as a new array.
        """
        frame_id = self._frame(frame)
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, _array(q))
        return pin.updateFramePlacement(model, data, frame_id).translation.copy()

    def jacobian(self, q: Vector, frame: str | None = None,
                 reference: Reference = 'world') -> Matrix:
        """Return the (6, nv) frame Jacobian [v; w] at the frame origin (see module doc)."""
        frame_id = self._frame(frame)
        return pin.computeFrameJacobian(self.model, self.data, _array(q), frame_id,
                                        _REFERENCE_FRAMES[reference]).copy()

    def frame_velocity(self, q: Vector, qd: Vector, frame: str | None = None,
                       reference: Reference = 'world') -> Vector:
        """Return the frame's twist [v; w] (6,) [m/s, rad/s]: J(q) qd."""
        frame_id = self._frame(frame)
        pin.forwardKinematics(self.model, self.data, _array(q), _array(qd))
        return pin.getFrameVelocity(self.model, self.data, frame_id,
                                    _REFERENCE_FRAMES[reference]).vector.copy()

    def frame_acceleration(self, q: Vector, qd: Vector, qdd: Vector,
                           frame: str | None = None, reference: Reference = 'world') -> Vector:
        """Return the frame origin's classical acceleration [a; dw] (6,) [m/s^2, rad/s^2].

        This is Eq. 51's Jdot qd + J qdd: the second time derivative of the origin's
        position, and the angular acceleration (not pinocchio's spatial acceleration).
        """
        frame_id = self._frame(frame)
        pin.forwardKinematics(self.model, self.data, _array(q), _array(qd), _array(qdd))
        return pin.getFrameClassicalAcceleration(self.model, self.data, frame_id,
                                                 _REFERENCE_FRAMES[reference]).vector.copy()

    def frame_motion(self, q: Vector, qd: Vector, qdd: Vector, frame: str | None = None
                     ) -> tuple[pin.SE3, Vector, Vector]:
        """Return worldMframe, the twist and the classical acceleration, both in frame axes.

        One forward-kinematics pass for what :meth:`placement`, :meth:`frame_velocity` and
        :meth:`frame_acceleration` (reference 'local') give one by one.
        """
        frame_id = self._frame(frame)
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, _array(q), _array(qd), _array(qdd))
        placement = pin.updateFramePlacement(model, data, frame_id)
        local = pin.ReferenceFrame.LOCAL
        return (placement.copy(), pin.getFrameVelocity(model, data, frame_id, local).vector,
                pin.getFrameClassicalAcceleration(model, data, frame_id, local).vector)

    def frame_drift(self, q: Vector, qd: Vector, frame: str | None = None) -> Vector:
        """Return the frame origin's classical acceleration at qdd = 0, in frame axes (6,).

        What :meth:`frame_motion` gives third for ``qdd = 0``, without the placement: the
        acceleration c(q, qd) = Jdot qd that the joints' velocities alone cause.
        """
        frame_id = self._frame(frame)
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, _array(q), _array(qd), self._rest)
        return pin.getFrameClassicalAcceleration(model, data, frame_id,
                                                 pin.ReferenceFrame.LOCAL).vector

    def inverse_kinematics(self, target: pin.SE3, q0: Vector, frame: str | None = None, *,
                           tolerance: float = 1e-12, max_iterations: int = 100,
                           damping: float = 1e-12) -> tuple[Vector, float]:
        """Solve placement(q, frame) = target by damped Gauss-Newton on SE(3), from ``q0``.

        The error is log6(worldMframe^-1 target), a twist in the frame's axes; the step uses
        its Jacobian -Jlog6 J_local, as pinocchio's inverse-kinematics example does.

        :return: the configuration and the final error norm [m, rad] (the caller decides
            whether that closes its chain well enough).
        """
        frame_id = self._frame(frame)
        q = _array(q0).copy()
        error_norm = np.inf
        for _ in range(max_iterations):
            pin.framesForwardKinematics(self.model, self.data, q)
            frameMtarget = self.data.oMf[frame_id].actInv(target)
            error = pin.log6(frameMtarget).vector
            error_norm = float(np.linalg.norm(error))
            if error_norm < tolerance:
                break
            jacobian = -pin.Jlog6(frameMtarget.inverse()) @ pin.computeFrameJacobian(
                self.model, self.data, q, frame_id, pin.ReferenceFrame.LOCAL)
            step = -jacobian.T @ np.linalg.solve(
                jacobian @ jacobian.T + damping * np.eye(6), error)
            q = pin.integrate(self.model, q, step)
        return q, error_norm

    def kinematics(self, q: Vector) -> ArmKinematics:
        """Return the arm's placements and Jacobians at ``q``, each computed once on demand."""
        return ArmKinematics(self, q)

    # --- dynamics (Eq. 30) -------------------------------------------------------------
    def inverse_dynamics(self, q: Vector, qd: Vector, qdd: Vector) -> Vector:
        """Return B = D(q) qdd + H(q, qd) qd + G(q) of Eq. 30, armature included [N m]."""
        return pin.rnea(self.model, self.data, _array(q), _array(qd), _array(qdd)).copy()

    def mass_matrix(self, q: Vector) -> Matrix:
        """Return the symmetric joint-space mass matrix D(q), armature included [kg m^2]."""
        mass = pin.crba(self.model, self.data, _array(q)).copy()
        return np.triu(mass) + np.triu(mass, 1).T

    def nonlinear_effects(self, q: Vector, qd: Vector) -> Vector:
        """Return H(q, qd) qd + G(q) [N m]."""
        return pin.nonLinearEffects(self.model, self.data, _array(q), _array(qd)).copy()

    def gravity_torques(self, q: Vector) -> Vector:
        """Return G(q), the torques that hold the arm still against gravity [N m]."""
        return pin.computeGeneralizedGravity(self.model, self.data, _array(q)).copy()


class ArmKinematics:
    """One arm's frame placements and Jacobians at one configuration, for one control step.

    A step asks for the same placement or Jacobian in several places (Strategy 1: the grasp,
    the load's frame, the split, the follower's capacity). Each is computed on first use by
    the :class:`ArmModel` method of the same name, so the numbers are exactly those, and
    kept: one forward-kinematics pass gives every frame's placement, one pass each Jacobian.
    What it returns is shared, so the arrays are read-only and the placements must not be
    changed in place. It holds a copy of ``q``: changing the caller's array does not change it.
    """

    __slots__ = ('arm', 'q', '_placements', '_translations', '_jacobians')

    def __init__(self, arm: ArmModel, q: Vector) -> None:
        """Keep ``q`` (nq,) [rad]; nothing is computed yet."""
        self.arm = arm
        self.q = np.array(q, dtype=np.float64)
        self._placements: dict[str | None, pin.SE3] | None = None
        self._translations: dict[str | None, Vector] = {}
        self._jacobians: dict[tuple[str | None, Reference], Matrix] = {}

    def placement(self, frame: str | None = None) -> pin.SE3:
        """Return worldMframe (default: the end effector), as ``ArmModel.placement``."""
        placements = self._placements
        if placements is None:
            arm = self.arm
            pin.framesForwardKinematics(arm.model, arm.data, self.q)
            oMf = arm.data.oMf
            ee = oMf[arm._ee_frame_id].copy()
            placements = self._placements = {None: ee, arm.ee_frame: ee,
                                             arm.sensor_frame: oMf[arm._sensor_frame_id].copy()}
        placement = placements.get(frame)
        if placement is None:
            placement = placements[frame] = self.arm.placement(self.q, frame)
        return placement

    def translation(self, frame: str | None = None) -> Vector:
        """Return the frame's origin in world (3,) [m]: ``placement(frame).translation``."""
        translation = self._translations.get(frame)
        if translation is None:
            translation = self._translations[frame] = self.placement(frame).translation
            translation.flags.writeable = False
        return translation

    def jacobian(self, frame: str | None = None, reference: Reference = 'world') -> Matrix:
        """Return the (6, nv) frame Jacobian, as ``ArmModel.jacobian`` (read-only)."""
        key = (frame, reference)
        jacobian = self._jacobians.get(key)
        if jacobian is None:
            arm = self.arm
            jacobian = pin.computeFrameJacobian(arm.model, arm.data, self.q, arm._frame(frame),
                                                _REFERENCE_FRAMES[reference]).copy()
            jacobian.flags.writeable = False
            self._jacobians[key] = jacobian
        return jacobian
