"""Which arms the cell knows and how each becomes an :class:`ArmModel`.

The project's PUMA 560 URDF (``urdf/puma560.urdf``, with the drive data a URDF cannot hold in
``urdf/puma560.yaml``), any URDF file, or an arm of example-robot-data by name (``ur5``,
``panda``): loaded by pinocchio, every name prefixed (``leader_``), the base placed in
``world``, the armature and torque limits set.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from dualarm_control.arm_model import STANDARD_GRAVITY, ArmModel, DriveData, Vector

PACKAGE_NAME = 'dualarm_control'


@dataclass(frozen=True)
class ExampleRobot:
    """Where an example-robot-data arm lives and which of its frames the cell uses."""

    urdf: str
    ee_frame: str
    sensor_frame: str
    locked_joints: tuple[str, ...] = ()


# URDF paths are relative to example-robot-data's ``robots`` folder.
EXAMPLE_ROBOTS = {
    'ur5': ExampleRobot('ur_description/urdf/ur5_robot.urdf', 'tool0', 'tool0'),
    'panda': ExampleRobot(
        'panda_description/urdf/panda.urdf', 'panda_hand_tcp', 'panda_link8',
        locked_joints=('panda_finger_joint1', 'panda_finger_joint2')),
}


def share_dir() -> Path:
    """Return the installed share folder of dualarm_control (or its source folder)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(PACKAGE_NAME))
    except (ImportError, LookupError, OSError):   # not installed: the source tree
        pass
    return Path(__file__).resolve().parent.parent


def puma560_urdf_path() -> Path:
    """Return the path of the project's PUMA 560 URDF."""
    return share_dir() / 'urdf' / 'puma560.urdf'


def load_drive_data(path: Path | None = None) -> DriveData:
    """Read an arm's drive YAML (default: the PUMA 560's, ``urdf/puma560.yaml``)."""
    path = path or share_dir() / 'urdf' / 'puma560.yaml'
    with open(path, encoding='utf-8') as stream:
        raw = yaml.safe_load(stream)
    names = tuple(raw['joint_names'])
    n = len(names)

    def vector(key: str) -> Vector:
        value = np.asarray(raw[key], dtype=float)
        if value.shape[0] != n:
            raise ValueError(f'{path}: {key} has {value.shape[0]} entries, expected {n}')
        return value

    poses = {name: np.deg2rad(np.asarray(q, dtype=float))
             for name, q in raw.get('poses_deg', {}).items()}
    return DriveData(
        joint_names=names,
        motor_inertia=vector('motor_inertia'),
        gear_ratio=vector('gear_ratio'),
        max_torque=vector('max_torque'),
        viscous_friction_motor=vector('viscous_friction_motor'),
        coulomb_friction_motor=vector('coulomb_friction_motor').reshape(n, 2),
        poses=poses,
    )


def example_robot_data_dir() -> Path:
    """Return example-robot-data's ``robots`` folder, from the ament index or its wheel."""
    candidates: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory('example-robot-data')) / 'robots')
    except (ImportError, LookupError, OSError):   # not on the ament index: the wheel
        pass
    try:
        import cmeel
        candidates.append(Path(cmeel.__file__).resolve().parent.parent
                          / 'cmeel.prefix' / 'share' / 'example-robot-data' / 'robots')
    except ImportError:
        pass
    for candidate in candidates:
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        'example-robot-data not found (looked in: '
        + ', '.join(str(c) for c in candidates) + '); install the example-robot-data wheel')


def _rename(model: pin.Model, prefix: str) -> None:
    """Prefix every joint and frame name except the universe's, in place."""
    if not prefix:
        return
    for joint_id in range(1, model.njoints):
        model.names[joint_id] = prefix + model.names[joint_id]
    for frame_id in range(len(model.frames)):
        frame = model.frames[frame_id]          # a copy: assign it back
        if frame.name != 'universe':
            frame.name = prefix + frame.name
            model.frames[frame_id] = frame


def _place_base(model: pin.Model, worldMbase: pin.SE3) -> None:
    """Move everything attached to the universe by worldMbase, in place."""
    for joint_id in range(1, model.njoints):
        if model.parents[joint_id] == 0:
            model.jointPlacements[joint_id] = worldMbase * model.jointPlacements[joint_id]
    for frame_id in range(1, len(model.frames)):
        frame = model.frames[frame_id]
        if frame.parentJoint == 0:
            frame.placement = worldMbase * frame.placement
            model.frames[frame_id] = frame


def load_urdf(path: str | Path, ee_frame: str, sensor_frame: str | None = None, *,
              prefix: str = '', base_placement: pin.SE3 | None = None,
              armature: Sequence[float] | None = None,
              torque_limits: Sequence[float] | None = None,
              locked_joints: Sequence[str] = (),
              gravity: Sequence[float] = STANDARD_GRAVITY,
              drive: DriveData | None = None) -> ArmModel:
    """Load an arm from a URDF file.

    :param ee_frame: end-effector frame, unprefixed name as in the URDF.
    :param sensor_frame: wrist force/torque sensor frame (default: the end effector).
    :param prefix: prepended to every joint and frame name (``'leader_'``).
    :param base_placement: worldMbase, the arm's base in ``world`` (default: identity).
    :param armature: joint-side armature per actuated joint [kg m^2] (default: URDF's, 0).
    :param torque_limits: per joint [N m] (default: the URDF's effort limits).
    :param locked_joints: joints frozen at 0 and removed (a gripper's fingers).
    :param gravity: in ``world`` [m/s^2].
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f'URDF not found: {path}')
    model = pin.buildModelFromUrdf(str(path))
    if locked_joints:
        missing = [name for name in locked_joints if not model.existJointName(name)]
        if missing:
            raise KeyError(f'{path}: joints to lock are not in the model: {missing}')
        model = pin.buildReducedModel(
            model, [model.getJointId(name) for name in locked_joints], pin.neutral(model))
    if model.nq != model.nv:
        raise ValueError(f'{path}: only arms of revolute/prismatic joints (nq == nv) are '
                         f'supported, this one has nq={model.nq}, nv={model.nv}')
    if armature is not None:
        model.armature = _per_joint(armature, model.nv, 'armature')
    if torque_limits is not None:
        model.effortLimit = _per_joint(torque_limits, model.nv, 'torque_limits')
    _rename(model, prefix)
    if base_placement is not None:
        _place_base(model, base_placement)
    arm = ArmModel(model, prefix + ee_frame,
                   prefix + sensor_frame if sensor_frame else None, drive)
    arm.set_gravity(gravity)
    return arm


def _per_joint(values: Sequence[float], n: int, what: str) -> Vector:
    array = np.asarray(values, dtype=float)
    if array.shape != (n,):
        raise ValueError(f'{what} needs {n} values, got shape {array.shape}')
    return array


def load_puma560(prefix: str = '', *, ee_frame: str = 'tool0',
                 sensor_frame: str = 'ft_sensor', **kwargs) -> ArmModel:
    """Load the project's PUMA 560 (AKB parameters, Craig convention) with its armature."""
    drive = load_drive_data()
    kwargs.setdefault('armature', drive.armature)
    kwargs.setdefault('torque_limits', drive.max_torque)
    return load_urdf(puma560_urdf_path(), ee_frame, sensor_frame, prefix=prefix,
                     drive=drive, **kwargs)


def load_example_robot(name: str, prefix: str = '', **kwargs) -> ArmModel:
    """Load an arm of example-robot-data by name (one of ``EXAMPLE_ROBOTS``)."""
    if name not in EXAMPLE_ROBOTS:
        raise KeyError(f'unknown example robot {name!r}; known: {sorted(EXAMPLE_ROBOTS)}')
    robot = EXAMPLE_ROBOTS[name]
    kwargs.setdefault('locked_joints', robot.locked_joints)
    return load_urdf(example_robot_data_dir() / robot.urdf, robot.ee_frame,
                     robot.sensor_frame, prefix=prefix, **kwargs)


def load_arm(description: str, prefix: str = '', **kwargs) -> ArmModel:
    """Load an arm from ``'puma560'``, an example-robot-data name, or a URDF path.

    A URDF path needs ``ee_frame`` (and optionally ``sensor_frame``) in ``kwargs``.
    """
    if description == 'puma560':
        return load_puma560(prefix, **kwargs)
    if description in EXAMPLE_ROBOTS:
        return load_example_robot(description, prefix, **kwargs)
    if description.endswith('.urdf'):
        if 'ee_frame' not in kwargs:
            raise ValueError(f'{description}: a URDF path needs ee_frame')
        ee_frame = kwargs.pop('ee_frame')
        return load_urdf(description, ee_frame, kwargs.pop('sensor_frame', None),
                         prefix=prefix, **kwargs)
    raise ValueError(f'unknown arm {description!r}: expected puma560, one of '
                     f'{sorted(EXAMPLE_ROBOTS)}, or a path ending in .urdf')
