"""Two arms rigidly holding one rigid load: closed-chain dynamics with pinocchio.

The plant is one pinocchio model: the leader arm, the follower arm (each from
:mod:`dualarm_control.arm_model`, prefixed ``leader_`` / ``follower_``) and the load as a
free-floating body whose frame ``load`` sits at its centre of mass. Two 6-D rigid
constraints (``CONTACT_6D``) weld each arm's wrist-sensor frame to its grasp frame on the
load; ``constraintDynamics`` gives the accelerations and the constraint wrenches of each step.
Drift is held by Baumgarte stabilisation (Kp = omega^2, Kd = 2 omega) and the state is
integrated with semi-implicit Euler at a fixed step.

Frames and signs:

- ``loadMleader_grasp`` / ``loadMfollower_grasp``: where each arm's sensor frame sits in the
  load frame when grasped.
- A sensor's true wrench is the wrench [f; tau] the load exerts on that arm, at the sensor
  origin, in the sensor frame. pinocchio's constraint force ``lambda_c`` of a constraint
  between joint 1 (the arm) and joint 2 (the load), expressed LOCAL to joint 1's constraint
  frame (the sensor frame), is the force the constraint applies to joint 1: exactly that.
  At rest the two forces rotated to ``world`` sum to m g (tested).
- Efforts are clamped at each joint's torque limit before they act, as a drive's current
  limit does; the state reports the clamped effort.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dualarm_control.arm_description import load_arm
from dualarm_control.arm_model import ArmModel
from dualarm_control.config import DEFAULT_BASE_XYZ
from dualarm_control.estimation.regressor import parameter_vector
from dualarm_control.trajectory import PAPER_Q_I_DEG
from dualarm_sim.model_error import ArmModelError, apply_model_error
from dualarm_sim.plant_state import ARM_ROLES, PlantState, StateFields
from dualarm_sim.sensors import SensorBank, SensorSpec

Vector = NDArray[np.float64]
Matrix3 = NDArray[np.float64]

SENSOR_BLOCK = 256     # steps the sensors keep per block (their noise drawn at once)


@dataclass(frozen=True)
class LoadSpec:
    """The rigid load: mass [kg] and inertia about its centre of mass [kg m^2] (3x3)."""

    mass: float = 8.0
    inertia: tuple[tuple[float, ...], ...] = ((0.02, 0, 0), (0, 0.17, 0), (0, 0, 0.17))

    def __post_init__(self) -> None:
        """Refuse a load that no rigid body can be."""
        inertia = np.asarray(self.inertia, dtype=float)
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f'load mass must be > 0 kg, got {self.mass!r}')
        if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T):
            raise ValueError(f'load inertia must be a symmetric 3x3 matrix, got {self.inertia}')
        moments = np.linalg.eigvalsh(inertia)
        if moments[0] <= 0 or moments[2] > moments[0] + moments[1] + 1e-12:
            raise ValueError('load inertia must be positive definite and obey the triangle '
                             f'inequality, got principal moments {moments}')

    def pinocchio_inertia(self) -> pin.Inertia:
        """Return the load's inertia in its own (centre-of-mass) frame."""
        return pin.Inertia(self.mass, np.zeros(3), np.asarray(self.inertia, dtype=float))


def _default_follower_base() -> pin.SE3:
    """Return the follower's base of the cell's default layout (config.DEFAULT_BASE_XYZ)."""
    return pin.SE3(np.eye(3), np.array(DEFAULT_BASE_XYZ['follower']))


# The follower's start pose that closes the chain at q_i with the default layout [deg].
DEFAULT_FOLLOWER_Q_GUESS_DEG = (90.0, -74.0, 210.0, 90.0, 90.0, 43.0)


@dataclass(frozen=True)
class PlantConfig:
    """Everything that defines the simulated cell; SI units, placements in ``world``.

    :ivar leader_torque_limits: per joint [N m], replaces the arm's limits (the paper's
        Section 4 sets joint 6 to 3 N m); None keeps the arm's.
    :ivar baumgarte_omega: bandwidth of the drift correction [rad/s]; Kp = omega^2,
        Kd = 2 omega. Keep omega * dt below about 0.5.
    :ivar friction: joint friction from the drive data (viscous and Coulomb, motor side
        mapped to the joint side), for arms that have drive data.
    :ivar load_lift_time: [s] the load starts on a fixture that carries its weight, and
        the arms take it over within this time (the fixture's upward force falls as
        1 - smoothstep(t / T), C2); 0: the arms hold it from t = 0 (a step of m g).
    :ivar load_push: a bump against the load (a collision): this force [N], world axes, at
        its centre of mass, as a half sine over ``load_push_window`` = (start, duration) [s];
        no duration: none. The wrists do not measure it, the load's motion does.
    :ivar physics: the engine that steps the cell: ``pinocchio`` (this module) or
        ``mujoco`` (dualarm_sim/mujoco_plant.py); dualarm_sim/physics.py builds either.
    :ivar model_error: the plant's links differ from the URDF the controllers use: each
        link's mass, centre of mass and inertia scaled by 1 + U(-spread, spread), drawn
        from ``model_error_seed`` (dualarm_sim/model_error.py); 0: the URDF's exactly.
    """

    leader_arm: str = 'puma560'
    follower_arm: str = 'puma560'
    leader_base: pin.SE3 = field(default_factory=pin.SE3.Identity)
    follower_base: pin.SE3 = field(default_factory=_default_follower_base)
    load: LoadSpec = field(default_factory=LoadSpec)
    loadMleader_grasp: pin.SE3 = field(
        default_factory=lambda: pin.SE3(np.eye(3), np.array([-0.25, 0.0, 0.0])))
    loadMfollower_grasp: pin.SE3 = field(   # from the side: sensor z along -x of the load
        default_factory=lambda: pin.SE3(pin.utils.rotate('y', -np.pi / 2),
                                        np.array([0.25, 0.0, 0.0])))
    follower_q_guess: tuple[float, ...] | None = field(
        default_factory=lambda: tuple(np.deg2rad(DEFAULT_FOLLOWER_Q_GUESS_DEG)))
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    dt: float = 1e-3
    baumgarte_omega: float = 300.0
    leader_torque_limits: tuple[float, ...] | None = None
    follower_torque_limits: tuple[float, ...] | None = None
    friction: bool = False
    load_lift_time: float = 0.0
    load_push: tuple[float, float, float] = (0.0, 0.0, 0.0)
    load_push_window: tuple[float, float] = (0.0, 0.0)
    leader_sensor: SensorSpec = field(default_factory=SensorSpec)
    follower_sensor: SensorSpec = field(default_factory=SensorSpec)
    seed: int = 0
    physics: str = 'pinocchio'
    model_error: float = 0.0
    model_error_seed: int = 0

    def __post_init__(self) -> None:
        """Refuse a configuration the integrator cannot run."""
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f'dt must be > 0 s, got {self.dt!r}')
        if not (len(self.load_push) == 3 and np.all(np.isfinite(self.load_push))
                and len(self.load_push_window) == 2
                and np.all(np.isfinite(self.load_push_window))
                and self.load_push_window[1] >= 0):
            raise ValueError(f'load_push must be 3 finite forces [N] and load_push_window '
                             f'(start, duration >= 0) [s], got {self.load_push!r}, '
                             f'{self.load_push_window!r}')
        if not (self.baumgarte_omega >= 0 and self.baumgarte_omega * self.dt <= 1.0):
            raise ValueError(f'baumgarte_omega must be in [0, 1/dt] = [0, {1 / self.dt:g}] '
                             f'rad/s, got {self.baumgarte_omega!r}')


class SteppedPlant:
    """A plant as PlantStepping, the node and the twin step it, whatever its physics.

    A subclass (DualArmPlant, MujocoPlant) has ``arms``, ``config``, ``state``, ``reset``
    and ``holding_torques``, and gives ``_take_command`` (check the efforts, hand them to
    its drives) and ``_physics_step`` (one ``dt``, the state after it).
    """

    def step(self, leader_effort: Vector, follower_effort: Vector) -> PlantState:
        """Apply the two efforts (clamped at the limits) for one ``dt``; return the state."""
        return self._physics_step(self._take_command(leader_effort, follower_effort))

    def advance(self, leader_effort: Vector, follower_effort: Vector,
                substeps: int = 1) -> PlantState:
        """Hold the two efforts over ``substeps`` steps of ``dt`` (one control period).

        The same as ``substeps`` calls of :meth:`step`, the efforts checked and clamped once.
        """
        command = self._take_command(leader_effort, follower_effort)
        for _ in range(substeps):
            state = self._physics_step(command)
        return state

    def true_load_parameters(self, role: str = 'follower') -> tuple[float, Vector, Matrix3,
                                                                  Vector]:
        """Return the load's mass, CoM, inertia about the CoM and L in ``role``'s sensor frame.

        :func:`true_load_parameters` of this plant's configuration.
        """
        return true_load_parameters(self.config, role)


class DualArmPlant(SteppedPlant):
    """The closed chain leader - load - follower, stepped at a fixed ``config.dt``."""

    def __init__(self, config: PlantConfig | None = None) -> None:
        """Build the model; call :meth:`reset` to place it."""
        self.config = config = config or PlantConfig()
        self.arms: dict[str, ArmModel] = cell_arms(config)
        # the links as they are, not as the URDF says: leader then follower, from one seed
        self.model_error: dict[str, ArmModelError] = {}
        if config.model_error > 0:
            rng = np.random.default_rng(config.model_error_seed)
            for role in ('leader', 'follower'):
                self.model_error[role] = apply_model_error(self.arms[role],
                                                           config.model_error, rng)
        leader, follower = self.arms['leader'], self.arms['follower']
        model = pin.appendModel(leader.model, follower.model, 0, pin.SE3.Identity())
        self._load_joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(),
                                          'load_joint')
        model.appendBodyToJoint(self._load_joint, config.load.pinocchio_inertia(),
                                pin.SE3.Identity())
        model.addBodyFrame('load', self._load_joint, pin.SE3.Identity(), 0)
        model.armature = np.concatenate([leader.armature, follower.armature, np.zeros(6)])
        model.gravity = pin.Motion(np.asarray(config.gravity, dtype=float), np.zeros(3))
        self.model = model
        self.data = model.createData()
        self._slices = {'leader': slice(0, leader.nv),
                        'follower': slice(leader.nv, leader.nv + follower.nv)}
        self._load_q = model.idx_qs[self._load_joint]
        self._load_v = model.idx_vs[self._load_joint]
        self._limit = np.concatenate([leader.torque_limits, follower.torque_limits])
        self._negative_limit = -self._limit
        self._tau = np.zeros(model.nv)
        self._applied = self._tau[:self._limit.shape[0]]      # the clamped efforts, in tau

        self._constraints = pin.StdVec_RigidConstraintModel()
        for role, grasp in (('leader', config.loadMleader_grasp),
                            ('follower', config.loadMfollower_grasp)):
            sensor = model.frames[model.getFrameId(self.arms[role].sensor_frame)]
            constraint = pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D, model, sensor.parentJoint, sensor.placement,
                self._load_joint, grasp, pin.ReferenceFrame.LOCAL)
            constraint.name = f'{role}_grasp'
            gains = constraint.m_baumgarte_parameters
            gains.Kp = config.baumgarte_omega ** 2
            gains.Kd = 2.0 * config.baumgarte_omega
            self._constraints.append(constraint)
        self._constraint_datas = pin.StdVec_RigidConstraintData()
        for constraint in self._constraints:
            self._constraint_datas.append(constraint.createData())
        pin.initConstraintDynamics(model, self.data, self._constraints, self._constraint_datas)
        self._prox = pin.ProximalSettings(1e-12, 1e-10, 10)
        # the sensors' rng is theirs alone: they draw their noise SENSOR_BLOCK steps ahead
        self._sensors = SensorBank((config.leader_sensor, config.follower_sensor), config.dt,
                                   np.random.default_rng(config.seed), SENSOR_BLOCK)
        self._state_fields = StateFields(self._slices, self._limit, self._load_q,
                                         self._load_v, self._sensors)
        self._friction = self._friction_coefficients() if config.friction else None
        self._acts_on_load = config.load_lift_time > 0 or config.load_push_window[1] > 0
        self._dt = config.dt
        self._dt_vector = np.full(model.nv, config.dt)     # faster than a float in a product
        self.q = pin.neutral(model)
        self.v = np.zeros(model.nv)
        self.acceleration = np.zeros(model.nv)
        self.state: PlantState | None = None

    # --- set-up ------------------------------------------------------------------------
    def reset(self, leader_q: Vector | None = None, follower_q_guess: Vector | None = None,
              leader_qd: Vector | None = None) -> float:
        """Place the leader at ``leader_q`` (default q_i of Eq. 47) and close the chain.

        The load follows from the leader's grasp; the follower's q is solved by inverse
        kinematics from ``follower_q_guess`` (default: ``config.follower_q_guess``, or the
        leader's q when that is None).
        ``leader_qd`` starts the chain moving; the follower's and the load's velocities are
        the least-squares solution of the constraint J v = 0.

        :return: the closure residual of the follower's inverse kinematics [m, rad].
        """
        leader, follower = self.arms['leader'], self.arms['follower']
        leader_q = (np.deg2rad(PAPER_Q_I_DEG) if leader_q is None
                    else np.asarray(leader_q, dtype=float))
        worldMload = leader.placement(leader_q, leader.sensor_frame) \
            * self.config.loadMleader_grasp.inverse()
        target = worldMload * self.config.loadMfollower_grasp
        guess = follower_q_guess if follower_q_guess is not None else (
            self.config.follower_q_guess if self.config.follower_q_guess is not None
            else leader_q)
        follower_q, residual = follower.inverse_kinematics(target, guess, follower.sensor_frame)
        q = np.empty(self.model.nq)
        q[self._slices['leader']] = leader_q
        q[self._slices['follower']] = follower_q
        q[self._load_q:self._load_q + 7] = pin.SE3ToXYZQUAT(worldMload)
        v = np.zeros(self.model.nv)
        if leader_qd is not None:
            v[self._slices['leader']] = leader_qd
            jacobian = self.constraint_jacobian(q)
            rest = slice(leader.nv, self.model.nv)
            v[rest] = -np.linalg.lstsq(jacobian[:, rest],
                                       jacobian[:, self._slices['leader']] @ v[
                                           self._slices['leader']], rcond=None)[0]
        self.q, self.v = q, v
        self.state = self._make_state(0, 0.0, np.zeros(self.model.nv),
                                      np.zeros(self._limit.shape[0]), np.zeros(12))
        self._sensors.reset()       # the first step's reading starts the filters
        return residual

    def holding_torques(self) -> dict[str, Vector]:
        """Return the joint torques that hold the present configuration at rest.

        The load's weight is split between the arms by the minimum-norm constraint wrench
        that balances it (least squares over both grasps), plus each arm's own gravity.
        """
        q = self.q
        jacobian = self.constraint_jacobian(q)            # (12, nv)
        gravity = pin.computeGeneralizedGravity(self.model, self.data, q)
        # Static balance of the whole chain: tau = g(q) - J^T lambda, with the load rows
        # (no actuator) requiring J_load^T lambda = g_load.
        load = slice(self._load_v, self._load_v + 6)
        lam = np.linalg.lstsq(jacobian[:, load].T, gravity[load], rcond=None)[0]
        tau = gravity - jacobian.T @ lam
        return {role: tau[self._slices[role]] for role in ARM_ROLES}

    # --- the step ----------------------------------------------------------------------
    def _take_command(self, leader_effort: Vector, follower_effort: Vector) -> Vector:
        """Check the efforts, clamp them into the joint torques; return them as asked (nv,)."""
        assert self.state is not None, 'call reset() first'
        command = checked_command(self.arms, leader_effort, follower_effort)
        applied = self._applied
        np.maximum(command, self._negative_limit, out=applied)
        np.minimum(applied, self._limit, out=applied)
        return command

    def _physics_step(self, command: Vector) -> PlantState:
        """Step ``dt`` with the clamped ``command`` in the joint torques; return the state."""
        tau = self._tau
        if self._friction is not None:
            tau = tau - self._friction_torque(self.v)
        if self._acts_on_load:
            tau[self._load_v:self._load_v + 3] = self._load_force(self.state.time)
        model, data = self.model, self.data
        # of the whole chain, at the start of the step (a new array)
        acceleration = pin.constraintDynamics(model, data, self.q, self.v, tau,
                                              self._constraints, self._constraint_datas,
                                              self._prox)
        dt = self._dt_vector
        v = self.v + acceleration * dt
        self.q = pin.integrate(model, self.q, v * dt)
        self.v, self.acceleration = v, acceleration
        step = self.state.step + 1
        self.state = state = self._make_state(step, step * self._dt, acceleration, command,
                                              data.lambda_c)
        return state

    # --- helpers -----------------------------------------------------------------------
    def _load_force(self, t: float) -> Vector | None:
        """Return what acts on the load at time t besides the arms, in its axes [N].

        :func:`load_force` in the load's axes: the free-flyer's generalized force is the
        body wrench at the load frame (its centre of mass) in its own axes.
        """
        force = load_force(self.config, t)
        if force is None:
            return None
        rotation = pin.XYZQUATToSE3(self.q[self._load_q:self._load_q + 7]).rotation
        return rotation.T @ force

    def constraint_jacobian(self, q: Vector) -> NDArray[np.float64]:
        """Return the (12, nv) Jacobian of the two grasp constraints at ``q``."""
        pin.computeJointJacobians(self.model, self.data, q)
        return pin.getConstraintsJacobian(self.model, self.data, self._constraints,
                                          self._constraint_datas).copy()

    def closure_errors(self, q: Vector | None = None) -> Vector:
        """Return each grasp's position error [m] (distance between sensor and grasp)."""
        q = self.q if q is None else q
        pin.forwardKinematics(self.model, self.data, q)
        errors = []
        for constraint in self._constraints:
            a = self.data.oMi[constraint.joint1_id] * constraint.joint1_placement
            b = self.data.oMi[constraint.joint2_id] * constraint.joint2_placement
            errors.append(np.linalg.norm(a.translation - b.translation))
        return np.array(errors)

    def energy(self) -> float:
        """Return kinetic plus potential energy of the whole chain [J]."""
        return (pin.computeKineticEnergy(self.model, self.data, self.q, self.v)
                + pin.computePotentialEnergy(self.model, self.data, self.q))

    def load_motion(self, v: Vector, acceleration: Vector) -> tuple[Vector, Vector]:
        """Return the load's body twist and spatial acceleration (6,) each, in its frame."""
        part = slice(self._load_v, self._load_v + 6)
        return v[part].copy(), acceleration[part].copy()

    def load_placement(self) -> pin.SE3:
        """Return worldMload (the load frame, at its centre of mass)."""
        return pin.XYZQUATToSE3(self.q[self._load_q:self._load_q + 7])

    def _make_state(self, step: int, time: float, acceleration: Vector, command: Vector,
                    forces: Vector) -> PlantState:
        """Record the step's constraint wrenches ``forces`` (12,) and return its state.

        The state is deferred: self.q, self.v, acceleration and command are fresh arrays each
        step, never written in place, and the sensors keep a copy of ``forces``.
        """
        return PlantState.deferred(time, step, self._state_fields, (
            self.q, self.v, acceleration, command, self._sensors.record(forces)))

    def _friction_coefficients(self) -> dict[str, tuple[Vector, Vector, Vector]]:
        coefficients = {}
        for role in ARM_ROLES:
            drive = self.arms[role].drive
            if drive is None:
                raise ValueError(f'friction needs drive data, which the {role} arm lacks')
            gear = np.abs(drive.gear_ratio)
            coefficients[role] = (gear ** 2 * drive.viscous_friction_motor,
                                  gear * drive.coulomb_friction_motor[:, 0],
                                  gear * np.abs(drive.coulomb_friction_motor[:, 1]))
        return coefficients

    def _friction_torque(self, v: Vector) -> Vector:
        """Viscous plus Coulomb joint friction, the Coulomb part smoothed over 1 mrad/s."""
        torque = np.zeros(self.model.nv)
        assert self._friction is not None
        for role in ARM_ROLES:
            viscous, coulomb_positive, coulomb_negative = self._friction[role]
            qd = v[self._slices[role]]
            coulomb = np.where(qd >= 0, coulomb_positive, coulomb_negative)
            torque[self._slices[role]] = viscous * qd + coulomb * np.tanh(qd / 1e-3)
        return torque


def load_force(config: PlantConfig, t: float) -> Vector | None:
    """Return what acts on the load at time t besides the arms, world axes [N].

    The fixture's force (``load_lift_time``: it pushes up at the centre of mass with
    (1 - w) of the weight, w the smoothstep of t / T) and the push (``load_push``); None
    when the cell has neither.
    """
    lift, (start, duration) = config.load_lift_time, config.load_push_window
    if not (lift > 0 or duration > 0):
        return None
    force = np.zeros(3)
    if lift > 0:
        x = min(max(t / lift, 0.0), 1.0)
        share = 1.0 - x ** 3 * (10.0 - 15.0 * x + 6.0 * x * x)
        force = -share * (config.load.mass * np.asarray(config.gravity, dtype=float))
    if duration > 0 and start <= t < start + duration:
        force = force + np.sin(np.pi * (t - start) / duration) * np.asarray(config.load_push)
    return force


def true_load_parameters(config: PlantConfig, role: str = 'follower') -> tuple[
        float, Vector, Matrix3, Vector]:
    """Return the load's mass, CoM, inertia about the CoM and L, in a sensor frame.

    The frame is ``role``'s wrist-sensor frame while grasped (the paper expresses L in
    the follower's end-effector frame): origin and axes of that frame.
    """
    grasp = config.loadMfollower_grasp if role == 'follower' else config.loadMleader_grasp
    inertia = grasp.inverse().act(config.load.pinocchio_inertia())
    mass, com = float(inertia.mass), np.array(inertia.lever)
    inertia_com = np.array(inertia.inertia)
    return mass, com, inertia_com, parameter_vector(mass, com, inertia_com)


def cell_arms(config: PlantConfig) -> dict[str, ArmModel]:
    """Return both arms of the cell by role, placed, in its gravity, with its torque limits."""
    arms = {}
    for role, description, base, limits in (
            ('leader', config.leader_arm, config.leader_base, config.leader_torque_limits),
            ('follower', config.follower_arm, config.follower_base,
             config.follower_torque_limits)):
        arm = load_arm(description, f'{role}_', base_placement=base, gravity=config.gravity)
        if limits is not None:
            if len(limits) != arm.nv or min(limits) <= 0:
                raise ValueError(f'{role}_torque_limits needs {arm.nv} values > 0 N m, '
                                 f'got {limits!r}')
            arm.model.effortLimit = np.asarray(limits, dtype=float)
        arms[role] = arm
    return arms


def checked_command(arms: dict[str, ArmModel], leader_effort: Vector,
                    follower_effort: Vector) -> Vector:
    """Return both arms' efforts as one array (leader first); ValueError if not finite.

    A dot product is finite only if every term is (one that overflows is checked again).
    """
    command = np.concatenate((leader_effort, follower_effort), dtype=float, casting='unsafe')
    leader, follower = arms['leader'].nv, arms['follower'].nv
    if command.shape != (leader + follower,) or not (
            math.isfinite(command.dot(command)) or np.isfinite(command).all()):
        raise ValueError(f'efforts must be {leader} + {follower} finite values, got '
                         f'{leader_effort!r}, {follower_effort!r}')
    return command
