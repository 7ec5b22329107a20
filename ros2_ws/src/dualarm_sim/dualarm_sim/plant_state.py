"""The plant's state after a step: each arm's joints and wrist reading, the load's motion.

A state the plant returns is deferred (:meth:`PlantState.deferred`): its arms, load pose and
load twist are built from the step's arrays by :class:`StateFields` when one is first read,
so a physics step inside a control period, which nobody reads, builds none of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dualarm_sim.sensors import Recorded, SensorBank

ARM_ROLES = ('leader', 'follower')
Vector = NDArray[np.float64]


@dataclass
class ArmState:
    """State of one arm after a step: joints in the arm model's order."""

    q: Vector          # [rad]
    qd: Vector         # [rad/s]
    qdd: Vector        # [rad/s^2]
    effort: Vector     # torque the drives applied, after the clamp [N m]
    at_limit: NDArray[np.bool_]   # the command was clamped at this joint
    wrench: Vector     # sensor reading (6,) in the sensor frame [N, N m]
    true_wrench: Vector  # the same without sensor imperfections


@dataclass
class PlantState:
    """Everything the plant knows after a step (truth; the sensors' readings included).

    The plant's own states are deferred (:meth:`deferred`): ``arms``, ``load_pose`` and
    ``load_twist`` are built from the step's arrays when one of them is first read, so a
    step nobody reads (one inside a control period) costs none of them.
    """

    time: float                  # [s]
    step: int
    arms: dict[str, ArmState]
    load_pose: pin.SE3           # worldMload, the load frame at its centre of mass
    load_twist: Vector           # [v; w] of the centre of mass, world axes [m/s, rad/s]

    @classmethod
    def deferred(cls, time: float, step: int, fields: StateFields,
                 arrays: tuple[Vector, ...]) -> PlantState:
        """Return the state whose other fields are ``fields(*arrays)``, built when first read."""
        state = object.__new__(cls)
        attributes = state.__dict__
        attributes['time'], attributes['step'] = time, step
        attributes['_deferred'] = (fields, arrays)
        return state

    def __getattr__(self, name: str):
        """Build the deferred fields when one is first read (only a field not set comes here)."""
        deferred = self.__dict__.get('_deferred')
        if deferred is None or name not in ('arms', 'load_pose', 'load_twist'):
            raise AttributeError(f'{type(self).__name__!r} object has no attribute {name!r}')
        fields, arrays = deferred
        self.arms, self.load_pose, self.load_twist = fields(*arrays)
        del self.__dict__['_deferred']
        return self.__dict__[name]


class StateFields:
    """What turns one step's arrays into a state's arms, load pose and load twist."""

    def __init__(self, slices: dict[str, slice], limit: Vector, load_q: int, load_v: int,
                 sensors: SensorBank) -> None:
        """``slices``: each arm's joints in the chain's v; ``limit``: the torque limits."""
        self.slices, self.limit, self.sensors = slices, limit, sensors
        self.load_q, self.load_v = load_q, load_v

    def __call__(self, q: Vector, v: Vector, acceleration: Vector, command: Vector,
                 recorded: Recorded) -> tuple[dict[str, ArmState], pin.SE3, Vector]:
        """Return the arms' states, worldMload and the load's twist of one step.

        ``command``: the efforts asked for (clamped here, as the step clamped them);
        ``recorded``: where the sensors keep the step's constraint wrenches (12,)
        (:meth:`SensorBank.record`). The arms' arrays are views of these.
        """
        limit = self.limit
        applied = np.minimum(np.maximum(command, -limit), limit)
        at_limit = np.abs(command) > limit
        readings = self.sensors.reading(recorded)
        forces = self.sensors.true_wrench(recorded)
        arms = {}
        for index, role in enumerate(ARM_ROLES):
            part, wrench = self.slices[role], slice(6 * index, 6 * index + 6)
            arms[role] = ArmState(
                q=q[part], qd=v[part], qdd=acceleration[part], effort=applied[part],
                at_limit=at_limit[part], wrench=readings[wrench],
                true_wrench=forces[wrench])
        pose = pin.XYZQUATToSE3(q[self.load_q:self.load_q + 7])
        body_twist = v[self.load_v:self.load_v + 6]
        twist = np.concatenate([pose.rotation @ body_twist[:3], pose.rotation @ body_twist[3:]])
        return arms, pose, twist
