"""The compensation supervisor's step, without ROS: the strategy switch of the cell.

One step takes what the node hears for step k (both arms' joints, the leader's reference
and tracking, the follower's wrist reading) and returns what the arms are sent for step
k+1: the wrench the follower adds on the object and the leader's feed-forward share, both
in world axes about the world origin [N, N m]. The strategies:

- ``none``: both zero;
- ``force_compensation`` (Strategy 2, Section 3): :mod:`dualarm_control.compensation`,
  ``direction`` 'saturation' (:class:`SaturationCompensation`) or 'paper' (Eqs. 42-46);
- ``load_estimation`` (Strategy 1, Section 2): once :meth:`Supervisor.set_load` gave a
  known load, its optimal distribution (:class:`KnownLoadStrategy`); before, the
  ``fallback`` strategy ('force_compensation' or 'none');
- ``wrench_feedforward`` (beyond the paper: the baseline a practitioner tries first, with
  no model of the load): F0 = w1 + w2, what the two wrists measure the arms exert on the
  load, is what the load needs (its weight and inertia); low-passed over
  ``feedforward_filter``, the follower is asked for ``feedforward_share`` of it and the
  leader feeds forward the rest, so that its position loop only sees what changed. A
  wrench scaled is the same at every point: each arm takes its share of F0's force and
  of its moment about any point. F0 is fed forward, not one wrist's reading, because an
  internal wrench (w1 = -w2) cancels in it: fed from one wrist, an internal wrench is held
  by both arms against each other and grows to their limits. The low-pass is part of the
  law, not a smoothing: F0 holds the load's inertial reaction to the arms' own pushes, so
  the loop through it closes on itself, and unfiltered it diverges (the paper's panel, no
  gravity).

The reference's acceleration is a backward difference of its velocity (the reference is
smooth; it belongs half a step back, which is the period's resolution anyway). What
integrates or differentiates spans the time since the step before (its stamp): the
control period in lockstep, longer after a state the supervisor never got.

When an estimate is used: an estimate stamped t_e (its newest sample) is offered with
:meth:`Supervisor.offer_load` and taken at the first step stamped at or after
t_e + ``estimate_latency``. In lockstep the estimator, which nothing waits for, is then
heard well before it is used, so a run does not depend on scheduling (composed or in
separate processes, the same to the bit); a real cell has such a latency anyway.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm_control.arm_model import ArmModel
from dualarm_control.compensation import (
    CompensationResult,
    ForceCompensation,
    SaturationCompensation,
)
from dualarm_control.config import (
    GRAVITY_PARAMETER,
    role_arm,
    role_arm_parameters,
    setting,
    setting_specs,
    settings_from,
)
from dualarm_control.distribution.known_load_strategy import (
    KnownLoadStrategy,
    StrategyOneStep,
    follower_capacity_at,
)
from dualarm_control.distribution.load_sharing import KnownLoad, LoadSharing
from dualarm_control.distribution.spatial import about_origin, cross, on_load
from dualarm_control.exchange import (
    DEFAULT_CONTROL_PERIOD,
    StepPeriod,
    clock_mode_parameter,
    control_period_parameter,
)
from dualarm_control.measured_gravity import MeasuredGravity
from dualarm_control.position_control import DELTA_PAPER
from dualarm_control.trajectory import JointSample, end_effector_motion

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
STRATEGIES = ('none', 'force_compensation', 'load_estimation', 'wrench_feedforward')
DIRECTIONS = ('saturation', 'paper')
FALLBACKS = ('force_compensation', 'none')


@dataclass(frozen=True)
class SupervisorSettings:
    """The supervisor's settings, each a parameter of the node (its spec beside it)."""

    strategy: str = setting(
        'force_compensation',
        "'none' (no compensation), 'force_compensation' (Strategy 2) or 'load_estimation' "
        '(Strategy 1: Strategy 2 until the load is estimated, then its optimal distribution) '
        "or 'wrench_feedforward' (the leader feeds forward its wrist reading, the follower "
        "takes a share of both arms' readings)", choices=STRATEGIES, read_only=False)
    fallback: str = setting(
        'force_compensation',
        "load_estimation: what runs until the load is known, 'force_compensation' or 'none'",
        choices=FALLBACKS)
    handover_time: float = setting(
        0.2, 'load_estimation: the distribution fades in over this time [s]', 1e-3, 100.0)
    estimate_latency: float = setting(
        0.05, 'load_estimation: an estimate is used this long (sim time) after its newest '
        'sample [s]', 0.0, 100.0)
    feedforward_share: float = setting(
        0.5, "wrench_feedforward: the follower's share of the load's measured wrench [1]",
        0.0, 1.0)
    feedforward_filter: float = setting(
        0.05, "wrench_feedforward: time constant of the measured wrench's low-pass [s]",
        0.0, 100.0)
    measured_gravity: bool = setting(
        False, "force_compensation (direction 'saturation') and load_estimation until the "
        "known load's split is in: the load's weight measured by both wrists "
        "(measured_gravity.py) shared as feedforward_share says; off: the leader's model "
        "lacks it until Strategy 2's integral or the estimate carries it "
        '(docs/strategies.md) [bool]')
    measured_gravity_time: float = setting(
        0.05, 'measured_gravity: time constant of its weighted least squares [s]', 1e-3, 100.0)
    measured_gravity_acceleration: bool = setting(
        True, "measured_gravity: fit the weight to the wrists' F0 less what the leader's "
        "sensor acceleration (its measured joint velocities' difference) explains; off: the "
        "fit takes the arms' own push for weight, which diverged under real timing [bool]")
    internal_wrench: tuple[float, ...] = setting(
        (0.0,) * 6, 'load_estimation: internal wrench z the leader exerts on the load at its '
        'grasp, world axes, the follower the opposite [N, N m]', lengths=(6,))
    direction: str = setting(
        'saturation', "'saturation' (the follower takes the leader's excess and missing "
        "force) or 'paper' (Eqs. 42-46 as printed)", choices=DIRECTIONS)
    position_error_bound: float = setting(DELTA_PAPER, 'delta of Eq. 24 [m]', 1e-9, 1.0)
    kp: float = setting(2.0e4, "paper: Eq. 25's gain [N/m]", 0.0, 1e9)
    damping: float = setting(0.05, "Eq. 26's damped inverse: lambda [m]", 0.0, 10.0)
    margin: float = setting(0.9, 'saturation: fraction of the limit a joint may use [1]',
                            1e-3, 1.0)
    excess_rate: float = setting(50.0, 'saturation: integral rate of the excess [1/s]',
                                 0.0, 999.0)
    error_gain: float = setting(
        5.0e5, 'saturation: integral gain of the position error [N/(m s)]', 0.0, 1e9)
    release_time: float = setting(
        1.0, 'compensation stays on this long after the leader is calm [s]', 0.0, 1e3)
    control_period: float = DEFAULT_CONTROL_PERIOD    # [s] the exchange's parameter

    def __post_init__(self) -> None:
        """Refuse names that are not strategies (numbers are checked where they are used)."""
        for name, value, allowed in (('strategy', self.strategy, STRATEGIES),
                                     ('direction', self.direction, DIRECTIONS),
                                     ('fallback', self.fallback, FALLBACKS)):
            if value not in allowed:
                raise ValueError(f'{name} must be one of {list(allowed)}, got {value!r}')


@dataclass(frozen=True)
class TrackingInput:
    """The leader's tracking of step k (dualarm_msgs/LeaderTracking)."""

    position_error: Vector     # x1 - x1d (3,), world [m]
    torque_required: Vector    # before the clamp [N m]
    torque_limit: Vector       # [N m]
    at_limit: NDArray[np.bool_]


@dataclass(frozen=True)
class SupervisorInputs:
    """What the supervisor hears for one step, as arrays (the exchange's STEP_INPUTS).

    Both arms' joints, the leader's reference and tracking, both wrists.
    """

    stamp_ns: int              # the step's stamp [ns]
    q1: Vector                 # the leader's joints [rad]
    qd1: Vector                # [rad/s]
    q1_reference: Vector       # the leader's reference q_d of the step [rad]
    qd1_reference: Vector      # [rad/s]
    tracking: TrackingInput
    q2: Vector                 # the follower's joints [rad]
    qd2: Vector                # [rad/s]
    follower_reading: Vector   # (6,) its wrist: what the load exerts on it, at the sensor
                               # origin, sensor axes [N, N m]
    leader_reading: Vector     # (6,) the leader's, the same way

    @classmethod
    def from_step(cls, stamp_ns: int, inputs) -> SupervisorInputs:
        """Return them from a step's inputs by STEP_INPUTS name (what StampJoin gives)."""
        (q1, qd1), (q1_reference, qd1_reference) = (inputs['leader_state'],
                                                    inputs['leader_reference'])
        q2, qd2 = inputs['follower_state']
        return cls(stamp_ns, q1, qd1, q1_reference, qd1_reference, inputs['tracking'], q2, qd2,
                   inputs['follower_wrench'], inputs['leader_wrench'])


@dataclass(frozen=True)
class SupervisorOutput:
    """What the arms are sent for one step, and what it came from."""

    follower_wrench: Vector             # (6,) on the object, world, about the origin
    leader_wrench: Vector               # (6,) the leader's feed-forward F1, same frame
    error: Vector                       # x1d - x1 (3,) [m]
    compensation: CompensationResult | None   # Strategy 2's step (also the fallback's)
    strategy1: StrategyOneStep | None   # Strategy 1's step, under 'load_estimation'


class Supervisor:
    """The strategy switch and the laws behind it, for two arm models."""

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> Supervisor:
        """Return the supervisor its node's checked parameters describe (supervisor_parameters).

        What the node's exchange, the twin and the offline replay build: both arms' models
        (:func:`supervisor_arms`) and the settings (:func:`supervisor_settings`).
        """
        return cls(*supervisor_arms(values), supervisor_settings(values))

    def __init__(self, leader: ArmModel, follower: ArmModel,
                 settings: SupervisorSettings) -> None:
        """Use both arms' own models (limits, gravity of the leader's)."""
        self.leader, self.follower = leader, follower
        self.settings = settings
        self.strategy = settings.strategy
        release_steps = int(round(settings.release_time / settings.control_period))
        bound, period = settings.position_error_bound, settings.control_period
        self._paper = ForceCompensation(bound, settings.kp, settings.damping,
                                        release_steps=release_steps)
        self._saturation = SaturationCompensation(
            bound, period, settings.margin, settings.excess_rate,
            settings.error_gain, settings.damping, release_steps=release_steps)
        fallback = self._saturation if settings.fallback == 'force_compensation' else None
        self._strategy1 = KnownLoadStrategy(
            LoadSharing(leader, follower,
                        internal_wrench=np.asarray(settings.internal_wrench, dtype=float)),
            fallback, max(1, int(round(settings.handover_time / settings.control_period))))
        self._previous_qd_reference: Vector | None = None
        self._previous_qd1: Vector | None = None
        self._measured = LowPass(settings.feedforward_filter)
        self._gravity = MeasuredGravity(leader.gravity, settings.measured_gravity_time)
        self._period = StepPeriod(settings.control_period)
        self._offered: list[tuple[int, KnownLoad]] = []   # (stamp it applies at [ns], load)
        self._latency_ns = int(round(settings.estimate_latency * 1e9))

    @property
    def load(self) -> KnownLoad | None:
        """The known load in use (Strategy 1), None before one was set."""
        return self._strategy1.load

    def set_load(self, load: KnownLoad | None) -> None:
        """Give Strategy 1 a (new) known load now, in the follower's sensor frame."""
        self._strategy1.set_load(load)

    def offer_load(self, stamp_ns: int, load: KnownLoad) -> None:
        """Offer a load estimated from data up to ``stamp_ns``: used after the latency."""
        self._offered.append((stamp_ns + self._latency_ns, load))

    def set_strategy(self, strategy: str) -> None:
        """Switch the strategy; what Strategy 2 integrated is dropped, Strategy 1 fades in."""
        if strategy not in STRATEGIES:
            raise ValueError(f'strategy must be one of {list(STRATEGIES)}, got {strategy!r}')
        self.strategy = strategy
        self._saturation.reset()
        self._measured = LowPass(self.settings.feedforward_filter)
        self._gravity.reset()
        self._previous_qd1 = None
        self._strategy1.restart()

    def step(self, inputs: SupervisorInputs) -> SupervisorOutput:
        """Return the wrenches of the step ``inputs`` are of."""
        stamp_ns, tracking = inputs.stamp_ns, inputs.tracking
        q1, qd1, q1_ref, qd1_ref = inputs.q1, inputs.qd1, inputs.q1_reference, inputs.qd1_reference
        q2, qd2 = inputs.q2, inputs.qd2
        follower_reading, leader_reading = inputs.follower_reading, inputs.leader_reading
        if self._offered:
            due = [entry for entry in self._offered if entry[0] <= stamp_ns]
            if due:
                self._offered = [entry for entry in self._offered if entry[0] > stamp_ns]
                self._strategy1.set_load(due[-1][1])
        leader = self.leader
        period = self._period.advance(stamp_ns)
        qdd1_ref = (np.zeros_like(qd1_ref) if self._previous_qd_reference is None
                    else (qd1_ref - self._previous_qd_reference) / period)
        self._previous_qd_reference = np.array(qd1_ref, dtype=float)
        error = -np.asarray(tracking.position_error, dtype=float)          # x1d - x1
        if self.strategy == 'none':
            zero = np.zeros(6)
            return SupervisorOutput(zero, zero, error, None, None)
        # each arm's placements and Jacobians once for the whole step, shared by its parts
        kinematics = (leader.kinematics(q1), self.follower.kinematics(q2))
        if self.strategy == 'wrench_feedforward':
            total = self._measured.update(
                self._measured_total(kinematics, leader_reading, follower_reading), period)
            share = self.settings.feedforward_share
            return SupervisorOutput(share * total, (1.0 - share) * total, error, None, None)
        jacobian = kinematics[0].jacobian()
        point = kinematics[0].translation()
        # the load's weight measured by the wrists (measured_gravity), None for none
        weight = self._weight(kinematics, leader_reading, follower_reading, period, q1, qd1)
        share = self.settings.feedforward_share
        if self.strategy == 'load_estimation':
            step = self._strategy1.step(
                q1, qd1, JointSample(q1_ref, qd1_ref, qdd1_ref), q2, qd2, jacobian1=jacobian,
                error=error, torque_required=tracking.torque_required,
                torque_limit=tracking.torque_limit, kinematics=kinematics, period=period)
            if weight is None:              # + 0.0: what adding a zero weight gives
                return SupervisorOutput(step.follower_wrench + 0.0, step.leader_wrench + 0.0,
                                        error, step.fallback, step)
            # the measured weight until the known load's split has faded in
            weight = (1.0 - step.handover) * weight
            return SupervisorOutput(step.follower_wrench + share * weight,
                                    step.leader_wrench + (1.0 - share) * weight, error,
                                    step.fallback, step)
        if self.settings.direction == 'saturation':
            capacity = follower_capacity_at(self.follower, q2, qd2, point, self.settings.margin,
                                            kinematics=kinematics[1])
            result = self._saturation.update(jacobian, error, tracking.torque_required,
                                             tracking.torque_limit, capacity, period)
        else:
            result = self._paper_step(inputs, qdd1_ref, kinematics[1], jacobian, error, point)
            weight = None                  # Eqs. 42-46 as printed: nothing beyond them
        if weight is None:
            return SupervisorOutput(about_origin(result.follower_wrench, point) + 0.0,
                                    np.zeros(6), error, result, None)
        return SupervisorOutput(about_origin(result.follower_wrench, point) + share * weight,
                                (1.0 - share) * weight, error, result, None)

    def _weight(self, kinematics, leader_reading, follower_reading, period, q1, qd1
                ) -> Vector | None:
        """Return the load's weight measured by the wrists now (measured_gravity), or None."""
        if not (self.settings.measured_gravity and self._gravity.active):
            return None
        acceleration = None
        if self.settings.measured_gravity_acceleration and self._previous_qd1 is not None:
            qdd1 = (np.asarray(qd1, dtype=float) - self._previous_qd1) / period
            acceleration = self.leader.frame_acceleration(
                q1, qd1, qdd1, self.leader.sensor_frame)[:3]
        self._previous_qd1 = np.array(qd1, dtype=float)
        return self._gravity.update(
            self._measured_total(kinematics, leader_reading, follower_reading),
            kinematics[0].placement(self.leader.sensor_frame), period, acceleration)

    def _measured_total(self, kinematics, leader_reading, follower_reading) -> Vector:
        """Return F0 = w1 + w2: what both wrists measure the arms exert on the load."""
        return (on_load(kinematics[0].placement(self.leader.sensor_frame), leader_reading)
                + on_load(kinematics[1].placement(self.follower.sensor_frame),
                          follower_reading))

    def _paper_step(self, inputs: SupervisorInputs, qdd1_ref: Vector, follower_at_q2,
                    jacobian: Matrix, error: Vector, point: Vector) -> CompensationResult:
        """Eqs. 23-46 as printed, with the follower's wrench on the object as F2."""
        leader, follower = self.leader, self.follower
        on_object = on_load(follower_at_q2.placement(follower.sensor_frame),
                            inputs.follower_reading)
        w2 = np.concatenate([on_object[:3], on_object[3:] - cross(point, on_object[:3])])
        _, planned_velocity, planned_acceleration = end_effector_motion(
            leader, JointSample(inputs.q1_reference, inputs.qd1_reference, qdd1_ref))
        return self._paper.update(
            jacobian, error, inputs.tracking.at_limit,
            leader.inverse_dynamics(inputs.q1, inputs.qd1, qdd1_ref),
            w2, planned_acceleration, planned_velocity, leader.gravity)


class LowPass:
    """First-order low-pass of a vector: y += (x - y) period / (tau + period); tau 0: y = x.

    Starts at its first input (no step from zero).
    """

    def __init__(self, tau: float) -> None:
        """Set the time constant [s] (>= 0)."""
        if not tau >= 0:
            raise ValueError(f'a low-pass needs a time constant >= 0 s, got {tau}')
        self.tau = float(tau)
        self.value: Vector | None = None

    def update(self, x: Vector, period: float) -> Vector:
        """Return the filtered value after a step of ``period`` [s] with input ``x``."""
        x = np.asarray(x, dtype=float)
        if self.value is None:
            self.value = x.copy()
        else:
            self.value = self.value + (x - self.value) * (period / (self.tau + period))
        return self.value.copy()


def supervisor_parameters():
    """Return the compensation_supervisor's parameter specs (units in the descriptions)."""
    leader = role_arm_parameters('leader')
    follower = role_arm_parameters('follower', exclude=('torque_limits',))
    gravity = GRAVITY_PARAMETER
    return leader + follower + (
        replace(gravity, description="gravity of both arms' models [m/s^2]; zeros: off"),
    ) + setting_specs(SupervisorSettings) + (control_period_parameter(),
                                             clock_mode_parameter())


def supervisor_arms(values: Mapping[str, Any]) -> tuple[ArmModel, ArmModel]:
    """Return the leader's and the follower's models the supervisor's ``values`` describe.

    What the node, the twin and the offline replay build: both arms in ``gravity``, the
    leader with its torque limits, the follower with its arm's own.
    """
    return role_arm(values, 'leader'), role_arm(values, 'follower')


def supervisor_settings(values) -> SupervisorSettings:
    """Return the settings from the node's parameter values (names of supervisor_parameters)."""
    return settings_from(SupervisorSettings, values,
                         control_period=float(values['control_period']))
