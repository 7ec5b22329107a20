"""The cell as a MuJoCo model, built by MuJoCo's own URDF compiler from the arms' URDFs.

What comes from where:

- Each arm's kinematics and link inertias: its URDF (the PUMA 560's, or example-robot-data's
  UR5), read by MuJoCo, not by pinocchio. Visual and collision geometry is left out: the
  cell is contact-free, and meshes are ``package://`` paths MuJoCo cannot resolve. Fixed
  joints are not fused, so the sensor frame stays a body of its own (``leader_ft_sensor``).
- What a URDF cannot hold, from the cell's configuration (the same :class:`PlantConfig`
  and arm data the pinocchio plant takes): bases, torque limits (motor actuators whose
  ``ctrlrange`` is the limit, so MuJoCo clamps), the drives' armature, joint friction
  (``damping`` viscous, ``frictionloss`` Coulomb), gravity and the step ``dt``.
- The load: a free body at its centre of mass with the scenario's mass and inertia, held
  by two weld equality constraints (body1 the load, body2 each arm's sensor body,
  ``relpose`` the grasp ``loadM*_grasp``). MuJoCo's constraints are soft: WELD_SOLREF and
  WELD_SOLIMP make them as stiff as MuJoCo integrates stably (a time constant of two
  steps, impedance 0.9999); docs/physics.md gives the drift this leaves.
- The wrist sensors: MuJoCo force and torque sensors at a site on each sensor body's
  origin, in its axes. They report the interaction between the sensor body and its parent
  link, which for a massless sensor body is the force the arm exerts on the load side:
  the wrench the load exerts on the arm (docs/hardware.md) is its negative.

A link whose URDF inertia MuJoCo refuses (the PUMA 560's link 1: no mass, inertia only
about its axis) takes the rigid body the model-error knob completes it to
(:func:`dualarm_sim.model_error.physical_body`): exact where it applies, refused elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import xml.etree.ElementTree as ElementTree

import mujoco
import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dualarm_control.arm_description import (
    EXAMPLE_ROBOTS,
    example_robot_data_dir,
    puma560_urdf_path,
)
from dualarm_control.arm_model import ArmModel
from dualarm_control.config import ConfigError
from dualarm_sim.model_error import physical_body
from dualarm_sim.plant_state import ARM_ROLES

Vector = NDArray[np.float64]

WELD_SOLREF = (2.0, 1.0)       # time constant [physics steps], damping ratio
WELD_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)   # impedance: as hard as MuJoCo allows


@dataclass(frozen=True)
class CellModel:
    """The compiled MuJoCo model and where each of the cell's quantities sits in it.

    :ivar qpos: the arms' joint positions in ``qpos``, leader then follower, each arm in
        its pinocchio model's joint order (the order of the cell's JointState messages).
    :ivar dofs: the same joints in ``qvel`` / ``qacc``; the actuators are in this order.
    :ivar load_qpos: the load's free joint in ``qpos`` (position, then w x y z).
    :ivar load_dof: the load's free joint in ``qvel`` (world linear, then body angular).
    :ivar sensors: the 12 entries of ``sensordata`` of both wrists [f; tau], leader first.
    :ivar treated: the links whose inertia :func:`_arm_spec` completed.
    """

    model: mujoco.MjModel
    spec: mujoco.MjSpec
    qpos: NDArray[np.intp]
    dofs: NDArray[np.intp]
    load_body: int
    load_qpos: int
    load_dof: int
    sensors: NDArray[np.intp]
    sensor_bodies: tuple[int, int]
    treated: tuple[str, ...]


def arm_urdf(description: str) -> tuple[Path, tuple[str, ...]]:
    """Return the URDF an arm description names and the joints its model locks."""
    if description == 'puma560':
        return puma560_urdf_path(), ()
    if description in EXAMPLE_ROBOTS:
        robot = EXAMPLE_ROBOTS[description]
        return example_robot_data_dir() / robot.urdf, tuple(robot.locked_joints)
    if description.endswith('.urdf'):
        return Path(description), ()
    raise ConfigError(f'unknown arm {description!r}: expected puma560, one of '
                      f'{sorted(EXAMPLE_ROBOTS)}, or a path ending in .urdf')


def _urdf_without_geometry(path: Path) -> str:
    """Return the URDF's text without its visual and collision elements."""
    root = ElementTree.parse(path).getroot()
    for link in root.iter('link'):
        for child in list(link):
            if child.tag in ('visual', 'collision'):
                link.remove(child)
    return ElementTree.tostring(root, encoding='unicode')


def _arm_spec(description: str, arm: ArmModel, prefix: str) -> tuple[mujoco.MjSpec,
                                                                     list[str]]:
    """Return one arm's spec from its URDF, locked joints removed, degenerate links completed.

    A link MuJoCo would refuse (no mass, or moments that no rigid body has) takes the body
    :func:`dualarm_sim.model_error.physical_body` completes it to: the same joint dynamics,
    where that exists (a hinge on the fixed base); a ConfigError naming it elsewhere.
    ``arm``: the same URDF as pinocchio reads it (its joints' names, ``prefix`` on them).
    """
    path, locked = arm_urdf(description)
    if not path.is_file():
        raise ConfigError(f'URDF not found: {path}')
    spec = mujoco.MjSpec.from_string(_urdf_without_geometry(path))
    spec.compiler.fusestatic = False
    for name in locked:                 # held at 0, as pinocchio's reduced model holds them
        joint = spec.joint(name)
        if joint is None:
            raise ConfigError(f'{path}: joint to lock {name!r} is not in the URDF')
        spec.delete(joint)
    completed = []
    for body in spec.bodies:
        if body.name == 'world' or not body.joints:
            continue                    # a frame on its parent: MuJoCo takes it massless
        joint_id = arm.model.getJointId(prefix + body.joints[0].name)
        try:
            inertia, changed = physical_body(arm.model, joint_id)
        except ValueError as error:
            raise ConfigError(f'link {body.name!r}: MuJoCo needs a rigid body: {error}') \
                from error
        if changed:
            _set_inertia(body, inertia.mass, np.asarray(inertia.inertia),
                         np.asarray(inertia.lever))
            completed.append(prefix + body.name)
    return spec, completed


def _set_inertia(body: mujoco.MjsBody, mass: float, inertia: NDArray[np.float64],
                 centre: NDArray[np.float64] | None = None) -> None:
    """Give ``body`` this mass and inertia about its centre of mass (3x3, body axes).

    ``centre``: where its centre of mass is, in the body's frame (None: as it was).

    As principal moments and the quaternion of their axes: a ``fullinertia`` set from
    Python on a body of an MjSpec compiles (mujoco 4.2) with its moments sorted but the
    axes left as the body's, which turns a load of inertia diag(0.02, 0.17, 0.17) into one
    of diag(0.17, 0.17, 0.02) (caught by the test of the mass matrix against pinocchio's).
    """
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    quaternion = np.zeros(4)
    mujoco.mju_mat2Quat(quaternion, axes.ravel())
    body.mass = float(mass)
    if centre is not None:
        body.ipos = np.asarray(centre, dtype=float).tolist()
    body.fullinertia = [np.nan] * 6
    body.inertia = moments.tolist()
    body.iquat = quaternion.tolist()
    body.explicitinertial = True


def _wxyz(placement: pin.SE3) -> list[float]:
    x, y, z, w = pin.Quaternion(placement.rotation).coeffs()
    return [w, x, y, z]


def build_cell_model(config, arms: dict[str, ArmModel]) -> CellModel:
    """Return the MuJoCo model of the cell ``config`` (a PlantConfig) describes.

    ``arms``: the cell's arm data by role (joint order, torque limits, armature, drive
    data; their dynamics are not used).
    """
    spec = mujoco.MjSpec()
    spec.modelname = 'dualarm_cell'
    spec.compiler.fusestatic = False
    option = spec.option
    option.timestep = config.dt
    option.gravity = list(config.gravity)
    option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    option.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    treated: list[str] = []
    for role, description, base in (('leader', config.leader_arm, config.leader_base),
                                    ('follower', config.follower_arm, config.follower_base)):
        prefix = f'{role}_'
        arm_spec, arm_treated = _arm_spec(description, arms[role], prefix)
        treated += arm_treated
        frame = spec.worldbody.add_frame(pos=base.translation, quat=_wxyz(base))
        frame.attach_body(arm_spec.worldbody.first_body(), prefix, '')
    load = spec.worldbody.add_body(name='load')
    load.add_freejoint(name='load_joint')
    _set_inertia(load, config.load.mass, np.asarray(config.load.inertia, dtype=float))
    _add_drives(spec, arms, config.friction)
    for role, grasp in (('leader', config.loadMleader_grasp),
                        ('follower', config.loadMfollower_grasp)):
        _add_grasp(spec, arms[role].sensor_frame, grasp, config.dt)
    try:
        model = spec.compile()
    except ValueError as error:
        raise ConfigError(f'MuJoCo cannot compile the cell: {error}') from error
    joints = [name for role in ARM_ROLES for name in arms[role].joint_names]
    sensors = np.concatenate([
        np.arange(model.sensor_adr[model.sensor(f'{frame}_{kind}').id],
                  model.sensor_adr[model.sensor(f'{frame}_{kind}').id] + 3)
        for frame in (arms['leader'].sensor_frame, arms['follower'].sensor_frame)
        for kind in ('force', 'torque')])
    load_joint = model.joint('load_joint')
    return CellModel(
        model=model, spec=spec,
        qpos=np.array([model.joint(name).qposadr[0] for name in joints], dtype=np.intp),
        dofs=np.array([model.joint(name).dofadr[0] for name in joints], dtype=np.intp),
        load_body=model.body('load').id, load_qpos=int(load_joint.qposadr[0]),
        load_dof=int(load_joint.dofadr[0]), sensors=sensors,
        sensor_bodies=(model.body(arms['leader'].sensor_frame).id,
                       model.body(arms['follower'].sensor_frame).id),
        treated=tuple(treated))


def _add_drives(spec: mujoco.MjSpec, arms: dict[str, ArmModel], friction: bool) -> None:
    """One motor per joint, clamped at its torque limit; armature and friction per joint."""
    for role in ARM_ROLES:
        arm = arms[role]
        if friction and arm.drive is None:
            raise ConfigError(f'friction needs drive data, which the {role} arm lacks')
        limits, armature = arm.torque_limits, arm.armature
        for index, name in enumerate(arm.joint_names):
            joint = spec.joint(name)
            if joint is None:
                raise ConfigError(f'joint {name!r} of the {role} arm is not in the MuJoCo '
                                  'model MuJoCo built from its URDF')
            joint.armature = float(armature[index])
            if friction:
                drive = arm.drive
                gear = abs(float(drive.gear_ratio[index]))
                joint.damping = gear ** 2 * float(drive.viscous_friction_motor[index])
                coulomb = np.abs(drive.coulomb_friction_motor[index])
                joint.frictionloss = gear * float(coulomb.mean())
            actuator = spec.add_actuator(name=f'{name}_motor', target=name,
                                         trntype=mujoco.mjtTrn.mjTRN_JOINT)
            actuator.set_to_motor()
            actuator.ctrllimited = True
            actuator.ctrlrange = [-float(limits[index]), float(limits[index])]


def _add_grasp(spec: mujoco.MjSpec, sensor_body: str, grasp: pin.SE3, dt: float) -> None:
    """Weld ``sensor_body`` to the load at ``grasp`` (loadMsensor); its F/T sensors."""
    body = spec.body(sensor_body)
    if body is None:
        raise ConfigError(f'sensor frame {sensor_body!r} is no body of the MuJoCo model '
                          '(it must be a URDF link)')
    weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
                             name1='load', name2=sensor_body, name=f'{sensor_body}_grasp')
    data = np.zeros(11)                 # anchor, relpose (pos, w x y z), torquescale
    data[3:6] = grasp.translation
    data[6:10] = _wxyz(grasp)
    data[10] = 1.0
    weld.data[:11] = data
    weld.solref = [WELD_SOLREF[0] * dt, WELD_SOLREF[1]]
    weld.solimp = list(WELD_SOLIMP)
    site = body.add_site(name=f'{sensor_body}_site')
    for kind, sensor_type in (('force', mujoco.mjtSensor.mjSENS_FORCE),
                              ('torque', mujoco.mjtSensor.mjSENS_TORQUE)):
        spec.add_sensor(name=f'{sensor_body}_{kind}', type=sensor_type,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site.name)
