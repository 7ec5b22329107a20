"""The cell's protective stop: when the plant (or a hardware driver) stops the arms itself.

A driver does not trust its controllers: it watches the arms and the object and stops
them, whatever the graph asks, when one of these holds (each bound a parameter):

- the leader's end effector is farther than ``position_error`` from where its reference
  puts it (the following error of the position loop; the reference is the leader's own
  ``/leader/joint_reference``, the position from the driver's model);
- a drive is asked for its torque limit or more for longer than ``saturation_time``, net:
  the time at the limit less the time off it since it was last free (a leaky bucket,
  which one continuous spell fills at its length; one spell at the limit is the paper's
  case, a loop that keeps asking for more than the arm has is not, nor one that chatters
  at the limit: the twin under real timing had the follower at its limits in 80 % of the
  steps in breaks too short for a spell to last 0.5 s);
- either grasp carries more than ``grasp_force`` or ``grasp_torque`` (what the object and
  the wrists tolerate; the simulator knows the true grasp wrench, a driver its sensors');
- a joint of either arm is outside its position limits (the arm's URDF: a driver's soft
  limits, inside the arm's hard stops; MuJoCo's joint limits are such stops, pinocchio's
  plant has none, so this is what makes both stop where a real arm would);
- the state is not finite.

Once tripped the stop holds: both arms' drives hold (``hold_mode``: position or brake)
whatever commands come, and the run ends ``stop_time`` later. The reason and the time go
to /sim/status and /diagnostics.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

from dualarm_control.arm_model import ArmModel
from dualarm_control.config import ParameterSpec, setting, setting_specs, settings_from
from dualarm_control.exchange import to_nanoseconds

Vector = NDArray[np.float64]


@dataclass(frozen=True)
class SafetyLimits:
    """The bounds of the protective stop (0 turns a bound off), each a parameter ``safety_*``."""

    position_error: float = setting(
        0.01, "protective stop when the leader's end effector is this far from its reference "
        '(/leader/joint_reference); 0: off [m]', 0.0, 10.0)
    saturation_time: float = setting(
        0.5, 'protective stop when a drive is asked for its torque limit or more for this '
        'long, net of the time off it; 0: off [s]', 0.0, 1e3)
    grasp_force: float = setting(
        1000.0, 'protective stop when either grasp carries a force above this; 0: off [N]',
        0.0, 1e6)
    grasp_torque: float = setting(
        250.0, 'protective stop when either grasp carries a torque above this; 0: off [N m]',
        0.0, 1e6)
    joint_limits: bool = setting(
        True, "protective stop when a joint of either arm is outside its position limits "
        "(the arm's URDF)")
    stop_time: float = setting(
        0.2, 'after a protective stop the drives hold this long, then the run ends [s]',
        0.0, 1e3)


def safety_parameters() -> tuple[ParameterSpec, ...]:
    """Return the plant's protective-stop parameter specs."""
    return setting_specs(SafetyLimits, 'safety_')


def safety_limits(values: Mapping) -> SafetyLimits:
    """Return the limits from parameter values (names of :func:`safety_parameters`)."""
    return settings_from(SafetyLimits, values, 'safety_')


class References:
    """The leader's newest references (q_d, qd_d) by stamp, and the one a state is checked with.

    A state is compared with the reference of its own stamp; when that has not come yet (a
    late answer, or the command published first), with the newest older one carried forward
    by its velocity to the state's time; none older than ``max_age`` [s] of sim time.
    """

    def __init__(self, keep: int = 8, max_age: float = 0.1) -> None:
        """Keep the newest ``keep`` references."""
        self.keep, self.max_age_ns = keep, to_nanoseconds(max_age)
        self._references: dict[int, tuple[Vector, Vector]] = {}

    def add(self, stamp: int, q: Vector, qd: Vector) -> None:
        """Keep the reference of the state stamped ``stamp`` [ns]."""
        self._references[stamp] = (q, qd)
        if len(self._references) > self.keep:
            del self._references[min(self._references)]

    def at(self, stamp: int) -> Vector | None:
        """Return the reference joint positions for the state ``stamp`` [ns], or None."""
        if stamp in self._references:
            return self._references[stamp][0]
        older = [s for s in self._references if s < stamp]
        if not older or stamp - max(older) > self.max_age_ns:
            return None
        q, qd = self._references[max(older)]
        return q + qd * ((stamp - max(older)) * 1e-9)


@dataclass(frozen=True)
class ProtectiveStop:
    """Why and when the arms were stopped."""

    reason: str
    time: float        # sim time of the state that tripped it [s]
    step: int          # its index (control periods)

    def as_dict(self) -> dict:
        """Return the stop as /sim/status and report.json give it."""
        return {'reason': self.reason, 'time_s': self.time, 'step': self.step}


class SafetyMonitor:
    """Watch every state and the commands that answered it; trip once a bound is passed."""

    def __init__(self, limits: SafetyLimits, arms: Mapping[str, ArmModel]) -> None:
        """Watch with the driver's models of the arms, by role.

        The leader's places its end effector; each arm's gives its torque and position
        limits.
        """
        self.limits = limits
        self.leader = arms['leader']
        self.torque_limits = {role: arm.torque_limits for role, arm in arms.items()}
        # the limits as floats, read once: every step is checked against them
        self._limit_values = {role: limit.tolist() for role, limit in self.torque_limits.items()}
        self._position_limits = {role: tuple(bound.tolist() for bound in arm.position_limits)
                                 for role, arm in arms.items()}
        self.stop: ProtectiveStop | None = None
        # per arm: the time at a limit net of the time off it (>= 0), and the last check's
        # (time, whether at a limit)
        self._saturated: dict[str, float] = dict.fromkeys(self.torque_limits, 0.0)
        self._last: dict[str, tuple[float, bool] | None] = dict.fromkeys(self.torque_limits)
        self.saturated_steps = dict.fromkeys(self.torque_limits, 0)
        self.position_error_max = 0.0

    @property
    def tripped(self) -> bool:
        """Whether the arms are stopped."""
        return self.stop is not None

    def position_error(self, q: Vector, q_reference: Vector) -> float:
        """Return the leader's end-effector distance from its reference [m]."""
        error = self.leader.translation(q) - self.leader.translation(q_reference)
        return math.sqrt(error.dot(error))          # np.linalg.norm's own sum and root

    def check(self, time: float, step: int, state, commands: Mapping[str, Vector | None],
              q_reference: Vector | None) -> ProtectiveStop | None:
        """Check state ``step`` (at ``time`` [s]) and the commands for its step.

        :param state: the plant's PlantState; :param commands: per arm, the effort about
            to be applied (None: the drives hold); :param q_reference: the leader's
            reference for this state (None: none known, the error is not checked).
        :return: the stop if this check tripped it.
        """
        if self.stop is not None:
            return None
        reason = self._reason(time, state, commands, q_reference)
        if reason is not None:
            self.stop = ProtectiveStop(reason, time, step)
            return self.stop
        return None

    def trip(self, time: float, step: int, reason: str) -> ProtectiveStop | None:
        """Stop the arms for a reason found outside the state (an input nobody can trust).

        :return: the stop if this call tripped it (None: stopped already).
        """
        if self.stop is not None:
            return None
        self.stop = ProtectiveStop(reason, time, step)
        return self.stop

    def _reason(self, time, state, commands, q_reference) -> str | None:
        limits = self.limits
        arms = state.arms
        # each arm's joints and grasp wrench as floats, once for every check below
        joints = {role: arm.q.tolist() for role, arm in arms.items()}
        wrenches = {role: arm.true_wrench.tolist() for role, arm in arms.items()}
        for role, arm in arms.items():
            # a sum is finite only if every term is (a NaN or inf anywhere makes it not)
            if not math.isfinite(sum(joints[role]) + sum(arm.qd.tolist())
                                 + sum(wrenches[role])):
                return f'the {role} state is not finite'
        if limits.joint_limits:
            for role, q in joints.items():
                outside = _outside(q, *self._position_limits[role])
                if outside is not None:
                    joint, value, low, high = outside
                    return (f'{role} joint {joint} is at {math.degrees(value):.2f} deg, '
                            f'outside its limits [{math.degrees(low):.1f}, '
                            f'{math.degrees(high):.1f}] deg')
        for role, wrench in wrenches.items():
            f0, f1, f2, n0, n1, n2 = wrench
            force = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
            torque = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            if limits.grasp_force > 0 and force > limits.grasp_force:
                return (f'the {role} grasp carries {force:.1f} N (> {limits.grasp_force:g} '
                        'N)')
            if limits.grasp_torque > 0 and torque > limits.grasp_torque:
                return (f'the {role} grasp carries {torque:.1f} N m (> '
                        f'{limits.grasp_torque:g} N m)')
        if q_reference is not None:
            error = self.position_error(arms['leader'].q, q_reference)
            self.position_error_max = max(self.position_error_max, error)
            if limits.position_error > 0 and error > limits.position_error:
                return (f"the leader's following error is {error * 1e3:.2f} mm (> "
                        f'{limits.position_error * 1e3:g} mm)')
        for role, command in commands.items():
            at_limit = command is not None and _at_limit(command, self._limit_values[role])
            last, self._last[role] = self._last[role], (time, at_limit)
            if last is not None:
                span = time - last[0]
                if not at_limit:
                    self._saturated[role] = max(self._saturated[role] - span, 0.0)
                elif last[1]:              # at the limit from the last check to this one
                    self._saturated[role] += span
            if not at_limit:
                continue
            self.saturated_steps[role] += 1
            held = self._saturated[role]
            if limits.saturation_time > 0 and held >= limits.saturation_time - 1e-9:
                return (f'the {role} drives were asked for their torque limit for '
                        f'{held:.3f} s net (>= {limits.saturation_time:g} s)')
        return None


def _outside(q: list[float], low: list[float], high: list[float]):
    """Return (joint number from 1, q, low, high) of the first joint outside, or None."""
    for joint, (value, lower, upper) in enumerate(zip(q, low, high, strict=True), start=1):
        if not lower <= value <= upper:
            return joint, value, lower, upper
    return None


def _at_limit(command: Vector, limits: list[float]) -> bool:
    """Return whether any joint's |command| is at or beyond its limit (NaN is not)."""
    for value, limit in zip(command.tolist(), limits, strict=True):
        if abs(value) >= limit:
            return True
    return False
