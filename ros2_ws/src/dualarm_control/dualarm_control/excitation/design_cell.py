"""The cell as the excitation design sees it: both arms' kinematics and torques along a path.

What the estimator (:mod:`dualarm_control.estimation.online_estimator`) will see of a leader
path is known before the path runs: the load moves with the leader's wrist, so the follower
sensor frame's twist, acceleration and orientation, hence every regressor W_i of Eq. 19 (and
the offsets' identity block), follow from the leader's kinematics alone. Here, without the
simulator, the cell's kinematics (:class:`DesignCell`): the leader's model with one more
frame, the follower's sensor as it sits on the grasped load (constant in the leader's sensor
frame); pinocchio gives its placement, twist and classical acceleration per sample, and the
leader's torque by RNEA plus J^T of the load's wrench. The follower's joints follow by
inverse kinematics of that frame (warm-started along the path), its velocities and
accelerations from its Jacobian, its torque by RNEA.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dualarm_control.arm_description import load_arm
from dualarm_control.arm_model import ArmModel
from dualarm_control.estimation.regressor import (
    parameter_vector,
    regressor,
    wrench_noise_covariance,
)

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

VIRTUAL_FRAME = 'design_follower_sensor'


@dataclass(frozen=True)
class PathFigures:
    """What a path asks of the cell over a time grid (ratios to the limits)."""

    leader_torque: float          # max_j |T_j| / limit_j, either arm carrying the load [1]
    follower_torque: float        # the same for the follower [1]
    leader_velocity: float        # max_j |qd_j| / limit_j [1]
    follower_velocity: float
    leader_position_margin: float   # min over joints of the distance to a limit [rad]
    follower_position_margin: float
    closure: float                # the follower's largest inverse-kinematics error [m, rad]


class DesignCell:
    """The cell as the design sees it: both arms, the grasp offset, noise, a design load."""

    def __init__(self, leader: ArmModel, follower: ArmModel,
                 leader_sensorMfollower_sensor: pin.SE3, follower_q_guess: Sequence[float],
                 gravity: Sequence[float], leader_sigma: Sequence[float],
                 follower_sigma: Sequence[float], load_parameters: Vector,
                 dt: float = 1e-3) -> None:
        """Take the arms (world placements), the grasp offset, sigmas [N, N m], L, dt [s].

        ``load_parameters``: the design load's L (10,) in the follower's sensor frame, for
        the torques only (the information does not depend on the load).
        """
        self.leader, self.follower = leader, follower
        self.model = pin.Model(leader.model)
        sensor = self.model.frames[self.model.getFrameId(leader.sensor_frame)]
        self._virtual = self.model.addFrame(pin.Frame(
            VIRTUAL_FRAME, sensor.parentJoint, sensor.parentFrame,
            sensor.placement * leader_sensorMfollower_sensor, pin.FrameType.OP_FRAME))
        self._sensor = self.model.getFrameId(leader.sensor_frame)
        self.data = self.model.createData()
        self.leaderMfollower = leader_sensorMfollower_sensor
        self.follower_q_guess = np.asarray(follower_q_guess, dtype=float)
        self.gravity = np.asarray(gravity, dtype=float)
        self.load_parameters = np.asarray(load_parameters, dtype=float)
        self.dt = float(dt)
        followerMleader = leader_sensorMfollower_sensor.inverse()
        sigma = wrench_noise_covariance(np.asarray(leader_sigma, float),
                                        np.asarray(follower_sigma, float),
                                        followerMleader.translation, followerMleader.rotation)
        self._whiten = np.linalg.inv(np.linalg.cholesky(sigma))
        self._follower_data = follower.model.createData()

    def rows(self, q: Matrix, qd: Matrix, qdd: Matrix) -> tuple[Matrix, Matrix, Matrix]:
        """Return the whitened [W E] (N, 6, 16), the load wrench (N, 6) and leader torques.

        Per leader sample (rows of q, qd, qdd [rad, rad/s, rad/s^2]): the regressor at the
        follower's sensor, the arms' total wrench on the design load there [N, N m], and the
        leader's torques (N, 2, n) [N m] carrying none of it and all of it.
        """
        model, data, frame = self.model, self.data, self._virtual
        local = pin.ReferenceFrame.LOCAL
        n = q.shape[0]
        rows = np.zeros((n, 6, 16))
        rows[:, :, 10:] = np.eye(6)
        wrenches = np.empty((n, 6))
        torques = np.empty((n, 2, model.nv))
        for i in range(n):
            # (RNEA's data.a is not the forward kinematics' acceleration: FK first)
            pin.forwardKinematics(model, data, q[i], qd[i], qdd[i])
            placement = pin.updateFramePlacement(model, data, frame)
            twist = pin.getFrameVelocity(model, data, frame, local).vector
            acceleration = pin.getFrameClassicalAcceleration(model, data, frame, local).vector
            w = regressor(acceleration[:3], twist[3:], acceleration[3:],
                          placement.rotation.T @ self.gravity)
            rows[i, :, :10] = w
            wrench = w @ self.load_parameters
            wrenches[i] = wrench
            at_leader = self.leaderMfollower.act(pin.Force(wrench[:3], wrench[3:])).vector
            pin.computeJointJacobians(model, data, q[i])
            jacobian = pin.getFrameJacobian(model, data, self._sensor, local)
            torques[i, 0] = pin.rnea(model, data, q[i], qd[i], qdd[i])
            torques[i, 1] = torques[i, 0] + jacobian.T @ at_leader
        return np.einsum('ab,nbc->nac', self._whiten, rows), wrenches, torques

    def follower_motion(self, q: Matrix, qd: Matrix, qdd: Matrix
                        ) -> tuple[Matrix, Matrix, Matrix, float]:
        """Return the follower's q, qd, qdd (N, n2) for leader samples, and the IK error.

        By inverse kinematics of the follower's sensor on the load, from
        ``follower_q_guess`` and then from the previous sample.
        """
        model, data, frame = self.model, self.data, self._virtual
        follower = self.follower
        fmodel, fdata = follower.model, self._follower_data
        fframe = fmodel.getFrameId(follower.sensor_frame)
        local = pin.ReferenceFrame.LOCAL
        n = q.shape[0]
        out_q, out_qd, out_qdd = (np.empty((n, fmodel.nv)) for _ in range(3))
        guess, worst = self.follower_q_guess, 0.0
        for i in range(n):
            pin.forwardKinematics(model, data, q[i], qd[i], qdd[i])
            target = pin.updateFramePlacement(model, data, frame)
            twist = pin.getFrameVelocity(model, data, frame, local).vector
            spatial = pin.getFrameAcceleration(model, data, frame, local).vector
            fq, error = follower.inverse_kinematics(target, guess, follower.sensor_frame,
                                                    tolerance=1e-10, max_iterations=20)
            worst = max(worst, error)
            jacobian = pin.computeFrameJacobian(fmodel, fdata, fq, fframe, local)
            fqd = np.linalg.solve(jacobian, twist)
            pin.forwardKinematics(fmodel, fdata, fq, fqd, np.zeros(fmodel.nv))
            drift = pin.getFrameAcceleration(fmodel, fdata, fframe, local).vector
            out_q[i], out_qd[i] = fq, fqd
            out_qdd[i] = np.linalg.solve(jacobian, spatial - drift)
            guess = fq
        return out_q, out_qd, out_qdd, worst

    def follower_torques(self, q: Matrix, qd: Matrix, qdd: Matrix, wrenches: Matrix
                         ) -> Matrix:
        """Return the follower's torques (N, 2, n2) [N m] carrying none and all of the load."""
        follower = self.follower
        fmodel, fdata = follower.model, self._follower_data
        fframe = fmodel.getFrameId(follower.sensor_frame)
        torques = np.empty((q.shape[0], 2, fmodel.nv))
        for i in range(q.shape[0]):
            tau = pin.rnea(fmodel, fdata, q[i], qd[i], qdd[i])
            jacobian = pin.computeFrameJacobian(fmodel, fdata, q[i], fframe,
                                                pin.ReferenceFrame.LOCAL)
            torques[i, 0] = tau
            torques[i, 1] = torques[i, 0] + jacobian.T @ wrenches[i]
        return torques

    def figures(self, trajectory, times: Vector) -> PathFigures:
        """Return what ``trajectory`` asks of both arms at ``times`` [s]."""
        q, qd, qdd = sample_path(trajectory, times)
        _, wrenches, torques = self.rows(q, qd, qdd)
        fq, fqd, fqdd, closure = self.follower_motion(q, qd, qdd)
        ftorques = self.follower_torques(fq, fqd, fqdd, wrenches)
        return PathFigures(
            _torque_ratio(torques, self.leader), _torque_ratio(ftorques, self.follower),
            float(np.max(np.abs(qd) / self.leader.model.velocityLimit)),
            float(np.max(np.abs(fqd) / self.follower.model.velocityLimit)),
            _position_margin(q, self.leader), _position_margin(fq, self.follower), closure)

    def information(self, trajectory, duration: float, step: int = 1) -> Matrix:
        """Return the (16, 16) information of [L; b] over [0, duration] at 1/dt.

        Every ``step``-th sample, weighted by ``step``.
        """
        times = np.arange(0.0, duration + 1e-12, step * self.dt)
        rows, _, _ = self.rows(*sample_path(trajectory, times))
        flat = rows.reshape(-1, 16)
        return step * (flat.T @ flat)


def design_cell(config, leader_sigma: Sequence[float], follower_sigma: Sequence[float],
                load_mass: float, load_inertia: Sequence[Sequence[float]]) -> DesignCell:
    """Return the DesignCell of a plant configuration and a design load.

    ``config``: dualarm_sim's PlantConfig, read by its fields (arms, bases, grasps, torque
    limits, follower_q_guess, gravity, dt).
    :param load_mass: [kg]; :param load_inertia: (3, 3) about its CoM, load axes [kg m^2].
    """
    leader = load_arm(config.leader_arm, 'leader_', base_placement=config.leader_base,
                      gravity=config.gravity)
    follower = load_arm(config.follower_arm, 'follower_', base_placement=config.follower_base,
                        gravity=config.gravity)
    for arm, limits in ((leader, config.leader_torque_limits),
                        (follower, config.follower_torque_limits)):
        if limits is not None:
            arm.model.effortLimit = np.asarray(limits, dtype=float)
    leaderMfollower = config.loadMleader_grasp.inverse() * config.loadMfollower_grasp
    load = config.loadMfollower_grasp.inverse().act(
        pin.Inertia(float(load_mass), np.zeros(3), np.asarray(load_inertia, dtype=float)))
    parameters = parameter_vector(float(load.mass), np.array(load.lever),
                                  np.array(load.inertia))
    return DesignCell(leader, follower, leaderMfollower, config.follower_q_guess,
                      config.gravity, leader_sigma, follower_sigma, parameters, config.dt)


def sample_path(trajectory, times: Vector) -> tuple[Matrix, Matrix, Matrix]:
    """Return q, qd, qdd (N, n) of ``trajectory`` at ``times`` [s]."""
    samples = [trajectory.sample(t) for t in times]
    return (np.array([s.q for s in samples]), np.array([s.qd for s in samples]),
            np.array([s.qdd for s in samples]))


def _torque_ratio(torques: Matrix, arm: ArmModel) -> float:
    return float(np.max(np.abs(torques) / arm.torque_limits))


def _position_margin(q: Matrix, arm: ArmModel) -> float:
    low, high = arm.position_limits
    return float(np.min(np.minimum(q - low, high - q)))

