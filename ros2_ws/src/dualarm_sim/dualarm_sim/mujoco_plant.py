"""The closed chain leader - load - follower stepped by MuJoCo instead of pinocchio.

The same interface as :class:`dualarm_sim.plant.DualArmPlant` (``arms``, ``config``,
``reset``, ``step``, ``advance``, ``state``, ``holding_torques``, ``true_load_parameters``),
the same :class:`PlantConfig`, the same sensors model (noise, bias, filter: SensorBank
over MuJoCo's true wrenches) and the same state layout (pinocchio's: each arm's joints,
then the load as x y z and a quaternion x y z w, its velocity as the body twist), so that
PlantStepping, the node and the twin run it unchanged. The model: dualarm_sim/mujoco_model.py.

What pinocchio still does here is set-up only: the follower's inverse kinematics that
closes the chain at the start (checked against MuJoCo's own kinematics, whose weld residual
is the returned one) and the arms' names and limits. Dynamics, the closure, the sensors
and the integration are MuJoCo's: ``mj_step`` with semi-implicit Euler at ``dt``; the
efforts clamped by the actuators' ``ctrlrange``; the fixture and the push as
``xfrc_applied`` at the load's centre of mass.

Frames and signs as docs/hardware.md: a sensor's true wrench is the wrench the load exerts
on the arm at the sensor origin in the sensor frame, the negative of what MuJoCo's force
and torque sensors report (they give the force across the sensor body's joint to its
parent, which for the massless sensor body is the arm's force on the load side).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dualarm_control.config import ConfigError
from dualarm_control.trajectory import PAPER_Q_I_DEG
from dualarm_sim.mujoco_model import build_cell_model
from dualarm_sim.plant import (
    SENSOR_BLOCK,
    PlantConfig,
    SteppedPlant,
    cell_arms,
    checked_command,
    load_force,
)
from dualarm_sim.plant_state import ARM_ROLES, PlantState, StateFields
from dualarm_sim.sensors import SensorBank

Vector = NDArray[np.float64]


def _cross(a: Vector, b: Vector) -> Vector:
    """Return a x b of two 3-vectors (numpy's cross costs more than the whole mj_step)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


class MujocoPlant(SteppedPlant):
    """The cell on MuJoCo physics, stepped at a fixed ``config.dt``."""

    def __init__(self, config: PlantConfig | None = None) -> None:
        """Build the MuJoCo model; call :meth:`reset` to place it."""
        self.config = config = config or PlantConfig()
        if config.model_error:
            raise ConfigError('model_error is a knob of the pinocchio plant: the MuJoCo '
                              "plant's model is MuJoCo's reading of the URDFs as they are")
        self.arms = cell_arms(config)
        self.cell = cell = build_cell_model(config, self.arms)
        self.model, self.data = cell.model, mujoco.MjData(cell.model)
        leader, follower = self.arms['leader'], self.arms['follower']
        self._slices = {'leader': slice(0, leader.nv),
                        'follower': slice(leader.nv, leader.nv + follower.nv)}
        self._arm_nv = leader.nv + follower.nv
        self._limit = np.concatenate([leader.torque_limits, follower.torque_limits])
        self._sensors = SensorBank((config.leader_sensor, config.follower_sensor), config.dt,
                                   np.random.default_rng(config.seed), SENSOR_BLOCK)
        self._state_fields = StateFields(self._slices, self._limit, self._arm_nv,
                                         self._arm_nv, self._sensors)
        self._acts_on_load = config.load_lift_time > 0 or config.load_push_window[1] > 0
        load_q, load_v = cell.load_qpos, cell.load_dof
        self._q_index = np.concatenate((cell.qpos, load_q + np.array([0, 1, 2, 4, 5, 6, 3])))
        self._v_index = np.concatenate((cell.dofs, load_v + np.arange(6)))
        self._load_wxyz = slice(load_q + 3, load_q + 7)
        self._rotation = np.zeros(9)
        # views of MjData's buffers, fixed for its life (each attribute read makes a new one)
        data = self.data
        self._qpos, self._qvel, self._qacc = data.qpos, data.qvel, data.qacc
        self._sensordata, self._ctrl, self._xmat = data.sensordata, data.ctrl, data.xmat
        self._xfrc = data.xfrc_applied
        self._dt = config.dt
        self.q = np.zeros(self._arm_nv + 7)
        self.v = np.zeros(self._arm_nv + 6)
        self.acceleration = np.zeros(self._arm_nv + 6)
        self.state: PlantState | None = None

    # --- set-up ------------------------------------------------------------------------
    def reset(self, leader_q: Vector | None = None, follower_q_guess: Vector | None = None,
              leader_qd: Vector | None = None) -> float:
        """Place the leader at ``leader_q`` (default q_i of Eq. 47) and close the chain.

        As DualArmPlant.reset; the load is placed by MuJoCo's kinematics of the leader,
        and the residual returned is the largest of the follower's inverse kinematics and
        the welds' position and orientation errors in MuJoCo [m, rad].
        """
        model, data, cell = self.model, self.data, self.cell
        follower = self.arms['follower']
        leader_q = (np.deg2rad(PAPER_Q_I_DEG) if leader_q is None
                    else np.asarray(leader_q, dtype=float))
        mujoco.mj_resetData(model, data)
        data.qpos[cell.qpos[self._slices['leader']]] = leader_q
        mujoco.mj_kinematics(model, data)
        worldMload = self._body_placement(cell.sensor_bodies[0]) \
            * self.config.loadMleader_grasp.inverse()
        target = worldMload * self.config.loadMfollower_grasp
        guess = follower_q_guess if follower_q_guess is not None else (
            self.config.follower_q_guess if self.config.follower_q_guess is not None
            else leader_q)
        follower_q, residual = follower.inverse_kinematics(target, guess, follower.sensor_frame)
        data.qpos[cell.qpos[self._slices['follower']]] = follower_q
        x, y, z, w = pin.Quaternion(worldMload.rotation).coeffs()
        data.qpos[cell.load_qpos:cell.load_qpos + 7] = [*worldMload.translation, w, x, y, z]
        mujoco.mj_forward(model, data)
        residual = max(residual, float(np.abs(data.efc_pos[:data.ne]).max()))
        if leader_qd is not None:
            jacobian = data.efc_J[:data.ne * model.nv].reshape(data.ne, model.nv)
            lead = cell.dofs[self._slices['leader']]
            rest = np.setdiff1d(np.arange(model.nv), lead)
            data.qvel[lead] = leader_qd
            data.qvel[rest] = -np.linalg.lstsq(jacobian[:, rest], jacobian[:, lead] @ leader_qd,
                                               rcond=None)[0]
            mujoco.mj_forward(model, data)
        self.q, self.v = self._pinocchio_q(), self._pinocchio_v()
        self.acceleration = np.zeros(self._arm_nv + 6)
        self.state = PlantState.deferred(0.0, 0, self._state_fields, (
            self.q, self.v, self.acceleration, np.zeros(self._arm_nv),
            self._sensors.record(np.zeros(12))))
        self._sensors.reset()
        return residual

    def holding_torques(self) -> dict[str, Vector]:
        """Return the joint torques that hold the present configuration at rest.

        MuJoCo's static balance: tau = b(q) - J^T f, b the gravity and J the welds'
        Jacobian, with f the minimum-norm constraint force that carries the load
        (J_load^T f = b_load).
        """
        model, data, cell = self.model, self.data, self.cell
        velocity = data.qvel.copy()
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        jacobian = data.efc_J[:data.ne * model.nv].reshape(data.ne, model.nv)
        bias = data.qfrc_bias.copy()
        load = slice(cell.load_dof, cell.load_dof + 6)
        force = np.linalg.lstsq(jacobian[:, load].T, bias[load], rcond=None)[0]
        tau = (bias - jacobian.T @ force)[cell.dofs]
        data.qvel[:] = velocity
        mujoco.mj_forward(model, data)
        return {role: tau[self._slices[role]] for role in ARM_ROLES}

    # --- the step ----------------------------------------------------------------------
    def _take_command(self, leader_effort: Vector, follower_effort: Vector) -> Vector:
        """Check the efforts and hand them to the actuators; return them as asked."""
        assert self.state is not None, 'call reset() first'
        command = checked_command(self.arms, leader_effort, follower_effort)
        self._ctrl[:] = command         # the actuators' ctrlrange clamps it
        return command

    def _physics_step(self, command: Vector) -> PlantState:
        """One ``mj_step``; return the state (the sensors' wrenches from its start)."""
        cell = self.cell
        if self._acts_on_load:
            self._xfrc[cell.load_body, :3] = load_force(self.config, self.state.time)
        mujoco.mj_step(self.model, self.data)
        forces = -self._sensordata[cell.sensors]
        # mj_step leaves the kinematics of the step's start: the load's rotation then
        rotation = self._xmat[cell.load_body].reshape(3, 3)
        acceleration = self._qacc[self._v_index]
        linear, angular = self.v[self._arm_nv:self._arm_nv + 3], self.v[self._arm_nv + 3:]
        acceleration[self._arm_nv:self._arm_nv + 3] = (
            rotation.T @ acceleration[self._arm_nv:self._arm_nv + 3]
            - _cross(angular, linear))
        self.q, self.v, self.acceleration = self._pinocchio_q(), self._pinocchio_v(), \
            acceleration
        step = self.state.step + 1
        self.state = PlantState.deferred(step * self._dt, step, self._state_fields, (
            self.q, self.v, acceleration, command, self._sensors.record(forces)))
        return self.state

    # --- pinocchio's layout ------------------------------------------------------------
    def _pinocchio_q(self) -> Vector:
        """Return the arms' q, then the load's x y z and quaternion x y z w."""
        return self._qpos[self._q_index]

    def _pinocchio_v(self) -> Vector:
        """Return the arms' qd, then the load's body twist (MuJoCo's linear is in world)."""
        v = self._qvel[self._v_index]
        mujoco.mju_quat2Mat(self._rotation, self._qpos[self._load_wxyz])
        linear = slice(self._arm_nv, self._arm_nv + 3)
        v[linear] = self._rotation.reshape(3, 3).T @ v[linear]
        return v

    def _body_placement(self, body: int) -> pin.SE3:
        return pin.SE3(self.data.xmat[body].reshape(3, 3).copy(), self.data.xpos[body].copy())

    # --- helpers -----------------------------------------------------------------------
    def closure_errors(self) -> Vector:
        """Return each grasp's position error [m] (the weld's, from MuJoCo's kinematics)."""
        return self._grasp_errors()[0]

    def closure_rotation_errors(self) -> Vector:
        """Return each grasp's orientation error [rad]."""
        return self._grasp_errors()[1]

    def _grasp_errors(self) -> tuple[Vector, Vector]:
        mujoco.mj_kinematics(self.model, self.data)
        load = self._body_placement(self.cell.load_body)
        positions, rotations = [], []
        for body, grasp in zip(self.cell.sensor_bodies, (self.config.loadMleader_grasp,
                                                         self.config.loadMfollower_grasp),
                               strict=True):
            sensor, held = self._body_placement(body), load * grasp
            positions.append(np.linalg.norm(sensor.translation - held.translation))
            rotations.append(np.linalg.norm(pin.log3(held.rotation.T @ sensor.rotation)))
        return np.array(positions), np.array(rotations)

    def energy(self) -> float:
        """Return kinetic plus potential energy of the whole chain [J] (MuJoCo's)."""
        model, data = self.model, self.data
        model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
        mujoco.mj_forward(model, data)
        model.opt.enableflags &= ~mujoco.mjtEnableBit.mjENBL_ENERGY
        return float(data.energy.sum())

    def load_placement(self) -> pin.SE3:
        """Return worldMload (the load frame, at its centre of mass)."""
        return pin.XYZQUATToSE3(self.q[self._arm_nv:])

    def to_xml(self) -> str:
        """Return the cell's model as MJCF (to look at, or to load in MuJoCo's viewer)."""
        return self.cell.spec.to_xml()
