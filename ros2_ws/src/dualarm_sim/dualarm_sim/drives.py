"""What the simulated drives do on their own when their command is missing or stale."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dualarm_control.arm_model import ArmModel

Vector = NDArray[np.float64]
HOLD_MODES = ('position', 'brake')


@dataclass(frozen=True)
class HoldSpec:
    """How a drive holds without a command.

    ``position``: the drive holds the position it had when the command stopped, with a PD
    law and its arm's own gravity model (no knowledge of the load), clamped at its limit;
    ``brake``: the drive damps the joint to a stop, -kd qd plus gravity, clamped likewise.

    :ivar kp: position gain [N m/rad]; :ivar kd: velocity gain [N m s/rad].
    """

    mode: str = 'position'
    kp: float = 2000.0
    kd: float = 50.0

    def __post_init__(self) -> None:
        """Name the wrong field."""
        if self.mode not in HOLD_MODES:
            raise ValueError(f'hold mode must be one of {HOLD_MODES}, got {self.mode!r}')
        if not (self.kp >= 0 and self.kd >= 0):
            raise ValueError(f'hold gains must be >= 0, got kp={self.kp}, kd={self.kd}')


def hold_torque(arm: ArmModel, spec: HoldSpec, q: Vector, qd: Vector,
                q_hold: Vector) -> Vector:
    """Return the torque a holding drive applies [N m] (the plant clamps it at the limit)."""
    torque = arm.gravity_torques(q) - spec.kd * qd
    if spec.mode == 'position':
        torque += spec.kp * (q_hold - q)
    return torque


class HoldingDrives:
    """The arms' drives: each applies its command, or holds where it has none.

    A drive without a command holds where it was when its commands stopped
    (:func:`hold_torque`), and follows commands again as soon as they come back.
    """

    def __init__(self, arms: dict[str, ArmModel], spec: HoldSpec) -> None:
        """``arms``: the plant's arm models by role."""
        self.arms, self.spec = arms, spec
        self.q_hold: dict[str, Vector | None] = dict.fromkeys(arms)

    def efforts(self, state, commands: dict[str, Vector | None]
                ) -> tuple[dict[str, Vector], dict[str, bool]]:
        """Return each arm's effort [N m], and the arms that began (True) or ended holding."""
        efforts, changes = {}, {}
        for role, command in commands.items():
            arm = state.arms[role]
            if command is None:
                if self.q_hold[role] is None:
                    self.q_hold[role] = arm.q.copy()
                    changes[role] = True
                command = hold_torque(self.arms[role], self.spec, arm.q, arm.qd,
                                      self.q_hold[role])
            elif self.q_hold[role] is not None:
                self.q_hold[role] = None
                changes[role] = False
            efforts[role] = command
        return efforts, changes
