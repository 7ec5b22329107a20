"""How a ros2_control cell's topics map to the cell's and back (no ROS): names, signs, order.

A real cell runs each arm under a controller manager with a ``joint_state_broadcaster``, a
``force_torque_sensor_broadcaster`` and an ``effort_controllers/JointGroupEffortController``
(one manager for both arms, their joints prefixed ``leader_`` and ``follower_`` in its
URDF, or one manager per arm with unprefixed names). What differs from the cell's contract
(docs/hardware.md), and what :class:`Ros2ControlMapping` does about it:

- joint states: the broadcaster publishes whatever joints its manager has, in its own
  order, named as in its URDF, on ``joint_states`` (one topic may carry both arms, one
  message one arm or both). Each arm's joints are taken out of a message (all of them or
  none: an arm with a joint missing is refused), ordered as the cell orders them and named
  ``<role>_<joint>``; a name no arm of that topic has is refused.
- wrenches: the broadcaster's ``frame_id`` is its parameter; its sign is the sensor's. The
  cell's is the wrench the load exerts on the arm (at the sensor origin, sensor axes).
  ``arm_on_tool`` (what many sensors report: the wrench the arm exerts on its tool) is
  negated; ``load_on_arm`` is taken as it is. The frame must be the one configured; the
  cell's message carries the cell's sensor frame.
- commands: the cell's effort command names its joints (any order) and carries the stamp
  of the state it answers; the effort controller takes the efforts alone (no names, no
  stamp) in the order of its ``joints`` parameter. A command is refused unless it names
  every joint of its arm once, and is not stamped ahead of the newest state sent.
- time: the broadcasters stamp with the manager's clock (ROS time, some 1.8e9 s), while the
  cell's trajectory runs on its states' stamps from 0 as the simulator's do. With
  ``time_origin: first_message`` every stamp is shifted by the first one taken (the same
  shift for all topics, so a state and its wrench keep one stamp); with ``driver`` they
  pass as they are (then give the leader a ``trajectory_start`` in that time).

Everything that goes out is finite: a non-finite or implausible value refuses the message.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm_control.config import ConfigError, ParameterSpec, resolve

Vector = NDArray[np.float64]
ROLES = ('leader', 'follower')
WRENCH_CONVENTIONS = ('load_on_arm', 'arm_on_tool')
TIME_ORIGINS = ('first_message', 'driver')
PUMA560_JOINTS = tuple(f'joint_{i}' for i in range(1, 7))
# as conversions.MAX_MAGNITUDE: no joint value or wrench of this cell comes near it [SI]
MAX_MAGNITUDE = 1e6


class MappingError(ValueError):
    """A message that must not be forwarded; the text says why."""


def _role_parameters(role: str) -> tuple[ParameterSpec, ...]:
    return (
        ParameterSpec(f'{role}_joints', list(PUMA560_JOINTS),
                      f"the {role}'s joints in the cell's order, without a prefix (the cell "
                      f'names them {role}_<joint>, as its arm model does)'),
        ParameterSpec(f'{role}_driver_prefix', f'{role}_',
                      f"prefix of the {role}'s joint names in the driver's joint states and "
                      "effort controller ('' when the arm has a controller manager of its "
                      'own)'),
        ParameterSpec(f'{role}_joint_states_topic', '/joint_states',
                      f"joint_state_broadcaster's topic with the {role}'s joints"),
        ParameterSpec(f'{role}_wrench_topic', f'/{role}_ft_broadcaster/wrench',
                      f"force_torque_sensor_broadcaster's topic of the {role}'s wrist "
                      '(~/wrench of the broadcaster)'),
        ParameterSpec(f'{role}_wrench_frame', f'{role}_ft_sensor',
                      "the broadcaster's frame_id (its frame_id parameter): another one is "
                      'refused'),
        ParameterSpec(f'{role}_wrench_reports', 'load_on_arm',
                      "what the sensor measures: 'load_on_arm' (the cell's sign) or "
                      "'arm_on_tool' (negated on the way)", choices=WRENCH_CONVENTIONS),
        ParameterSpec(f'{role}_sensor_frame', f'{role}_ft_sensor',
                      "the cell's frame of the wrist sensor (its arm model's sensor frame)"),
        ParameterSpec(f'{role}_command_topic', f'/{role}_effort_controller/commands',
                      "JointGroupEffortController's topic (~/commands of the controller)"),
        ParameterSpec(f'{role}_command_joints', [f'{role}_{name}' for name in PUMA560_JOINTS],
                      "the effort controller's joints parameter, in its order (the driver's "
                      'names: each of the joints with the driver prefix, once)'),
    )


ADAPTER_PARAMETERS = tuple(spec for role in ROLES for spec in _role_parameters(role)) + (
    ParameterSpec('time_origin', 'first_message',
                  "'first_message': stamps shifted so that the first message taken is at "
                  "0 s (the cell's trajectory time); 'driver': stamps as published",
                  choices=TIME_ORIGINS),
    ParameterSpec('command_timeout', 0.1,
                  'an arm without a cell command for this long (wall time, while its states '
                  'come) is stale on /diagnostics: the effort controller keeps applying the '
                  'last one [s]', 1e-3, 1e3),
)


@dataclass(frozen=True)
class ArmWiring:
    """One arm's names and topics on both sides.

    :ivar joints: the cell's joint names, in the cell's order (``leader_joint_1`` ...).
    :ivar driver_joints: the driver's name of each of ``joints`` (same order).
    :ivar command_order: for each joint of the controller's ``joints``, its index in
        ``joints``: the controller's data[i] = the cell's effort[command_order[i]].
    """

    role: str
    joints: tuple[str, ...]
    driver_joints: tuple[str, ...]
    state_topic: str
    wrench_topic: str
    wrench_frame: str
    wrench_sign: float          # +1 or -1
    sensor_frame: str
    command_topic: str
    command_joints: tuple[str, ...]
    command_order: tuple[int, ...]


@dataclass(frozen=True)
class ArmState:
    """One arm's joints of a joint state, in the cell's order [rad, rad/s, N m]."""

    position: Vector
    velocity: Vector
    effort: Vector


def _strings(values: Sequence[Any], name: str) -> tuple[str, ...]:
    if not all(isinstance(v, str) for v in values):
        raise ConfigError(f'parameter {name!r} = {list(values)!r}: expected strings')
    return tuple(values)


def arm_wiring(values: Mapping[str, Any], role: str) -> ArmWiring:
    """Return one arm's wiring from checked parameter values; ConfigError naming the fault."""
    names = _strings(values[f'{role}_joints'], f'{role}_joints')
    if not names or '' in names or len(set(names)) != len(names):
        raise ConfigError(f'parameter {role}_joints = {list(names)!r}: expected distinct, '
                          'non-empty names')
    prefix = values[f'{role}_driver_prefix']
    driver = tuple(prefix + name for name in names)
    order = _strings(values[f'{role}_command_joints'], f'{role}_command_joints')
    if sorted(order) != sorted(driver):
        raise ConfigError(f'parameter {role}_command_joints = {list(order)!r}: expected each '
                          f"of the driver's joints {list(driver)} once")
    return ArmWiring(
        role=role, joints=tuple(f'{role}_{name}' for name in names), driver_joints=driver,
        state_topic=values[f'{role}_joint_states_topic'],
        wrench_topic=values[f'{role}_wrench_topic'],
        wrench_frame=values[f'{role}_wrench_frame'],
        wrench_sign=-1.0 if values[f'{role}_wrench_reports'] == 'arm_on_tool' else 1.0,
        sensor_frame=values[f'{role}_sensor_frame'],
        command_topic=values[f'{role}_command_topic'], command_joints=order,
        command_order=tuple(driver.index(name) for name in order))


def _finite(values: Sequence[float], what: str) -> Vector:
    array = np.asarray(values, dtype=float)
    if all(-MAX_MAGNITUDE <= v <= MAX_MAGNITUDE for v in array.tolist()):
        return array
    raise MappingError(f'{what} is not finite or implausibly large (> {MAX_MAGNITUDE:g}): '
                       f'{array.tolist()}')


class Ros2ControlMapping:
    """Both arms' mapping between ros2_control's topics and the cell's (see the module)."""

    def __init__(self, values: Mapping[str, Any]) -> None:
        """Check the parameters (:data:`ADAPTER_PARAMETERS`); ConfigError naming a fault."""
        values = resolve(ADAPTER_PARAMETERS, values)
        self.arms = {role: arm_wiring(values, role) for role in ROLES}
        self.shift_stamps = values['time_origin'] == 'first_message'
        self.command_timeout = float(values['command_timeout'])
        self.topics: dict[str, tuple[ArmWiring, ...]] = {}     # state topic -> its arms
        for arm in self.arms.values():
            self.topics.setdefault(arm.state_topic, ())
            self.topics[arm.state_topic] += (arm,)
        for topic, arms in self.topics.items():
            shared = set.intersection(*(set(a.driver_joints) for a in arms)) if len(
                arms) > 1 else set()
            if shared:
                raise ConfigError(f'both arms are on {topic} with the joint names '
                                  f'{sorted(shared)}: give them their own driver_prefix or '
                                  'joint_states_topic')
        for kind in ('wrench_topic', 'command_topic'):
            if len({getattr(a, kind) for a in self.arms.values()}) < len(self.arms):
                raise ConfigError(f'both arms have the {kind} '
                                  f'{getattr(self.arms[ROLES[0]], kind)!r}')
        self._index = {topic: {name: (arm.role, i) for arm in arms
                               for i, name in enumerate(arm.driver_joints)}
                       for topic, arms in self.topics.items()}
        self.origin: int | None = None                  # [ns] the shift, once known
        self.newest_state: dict[str, int | None] = dict.fromkeys(ROLES)   # cell time [ns]

    def cell_stamp(self, stamp_ns: int) -> int:
        """Return a driver stamp [ns] in the cell's time; MappingError before the origin."""
        if not self.shift_stamps:
            return stamp_ns
        if self.origin is None:
            self.origin = stamp_ns
        if stamp_ns < self.origin:
            raise MappingError(f'stamp {stamp_ns * 1e-9:.9f} s is before the first message '
                               f'taken ({self.origin * 1e-9:.9f} s), the cell time origin')
        return stamp_ns - self.origin

    def joint_states(self, topic: str, stamp_ns: int, names: Sequence[str],
                     position: Sequence[float], velocity: Sequence[float],
                     effort: Sequence[float]) -> tuple[int, dict[str, ArmState]]:
        """Return a driver joint state's stamp in cell time and each arm it holds.

        Every name must belong to an arm of ``topic``, once; an arm present must be whole;
        position, velocity and effort must have one finite value per name.
        """
        index = self._index[topic]
        names = list(names)
        if not names:
            raise MappingError('no joints')
        for field, values in (('position', position), ('velocity', velocity),
                              ('effort', effort)):
            if len(values) != len(names):
                raise MappingError(f'{field} has {len(values)} values for {len(names)} '
                                   'joint names')
        unknown = [name for name in names if name not in index]
        if unknown:
            raise MappingError(f'unknown joints {unknown} (expected those of '
                               f'{[a.role for a in self.topics[topic]]}: '
                               f'{sorted(index)})')
        if len(set(names)) != len(names):
            raise MappingError(f'duplicate joint names: {names}')
        rows: dict[str, list[int | None]] = {}
        for row, name in enumerate(names):
            role, joint = index[name]
            rows.setdefault(role, [None] * len(self.arms[role].joints))[joint] = row
        for role, order in rows.items():
            missing = [self.arms[role].driver_joints[j] for j, row in enumerate(order)
                       if row is None]
            if missing:
                raise MappingError(f'{role}: missing joints {missing} (got {names})')
        columns = {field: _finite(values, field) for field, values in
                   (('position', position), ('velocity', velocity), ('effort', effort))}
        stamp = self.cell_stamp(stamp_ns)
        arms = {role: ArmState(*(columns[field][order] for field in
                                 ('position', 'velocity', 'effort')))
                for role, order in rows.items()}
        for role in arms:
            self.newest_state[role] = max(stamp, self.newest_state[role] or stamp)
        return stamp, arms

    def wrench(self, role: str, stamp_ns: int, frame_id: str,
               wrench: Sequence[float]) -> tuple[int, Vector]:
        """Return a broadcaster's wrench (6,) [N, N m] with the cell's sign, in cell time."""
        arm = self.arms[role]
        if frame_id != arm.wrench_frame:
            raise MappingError(f'frame_id {frame_id!r} is not {arm.wrench_frame!r} '
                               f'({role}_wrench_frame)')
        values = _finite(wrench, 'wrench')
        return self.cell_stamp(stamp_ns), arm.wrench_sign * values

    def command(self, role: str, stamp_ns: int, effort: Vector) -> list[float]:
        """Return a cell command's efforts (in the cell's order) in the controller's order.

        ``effort`` is checked already (every joint once, finite: conversions.joint_values);
        the stamp [ns, cell time] must not be ahead of the newest state sent to the arm.
        """
        newest = self.newest_state[role]
        if newest is None:
            raise MappingError(f'no {role} state was sent yet: a command answers one')
        if stamp_ns > newest:
            raise MappingError(f'stamp {stamp_ns * 1e-9:.9f} s is ahead of the newest '
                               f'{role} state sent, {newest * 1e-9:.9f} s')
        values = np.asarray(effort, dtype=float).tolist()
        return [values[i] for i in self.arms[role].command_order]

