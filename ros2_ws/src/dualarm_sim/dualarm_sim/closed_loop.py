"""The cell's control loop in one Python loop, without ROS: for benchmarks and tests.

The same core objects the nodes wrap, exchanged in the lockstep order of the graph: state
k in, both commands for k out, one plant step. :func:`run_closed_loop`: plant, leader and
follower (zero desired wrench, no supervisor). :func:`run_scenario`: every node of a
scenario file, the supervisor's strategies and the estimator included.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
import math
from pathlib import Path
from typing import Any

import numpy as np

from dualarm_control.arm_description import load_arm
from dualarm_control.config import (
    resolve,
)
from dualarm_control.distribution.load_sharing import KnownLoad
from dualarm_control.distribution.spatial import in_frame
from dualarm_control.estimation.estimate import estimate_errors
from dualarm_control.estimation.estimate_status import CONVERGED, STATUS_NAMES
from dualarm_control.estimation.estimate_stream import EstimationStream
from dualarm_control.estimation.estimator_settings import estimator_parameters
from dualarm_control.exchange import (
    DEFAULT_CONTROL_PERIOD,
    SUPERVISOR_INPUT_DEPTH,
    PreviousStepInput,
    StepPeriod,
    to_nanoseconds,
)
from dualarm_control.force_control import FOLLOWER_PARAMETERS, FollowerController
from dualarm_control.position_control import LEADER_PARAMETERS, LeaderController, LeaderGains
from dualarm_control.supervisor import (
    Supervisor,
    SupervisorInputs,
    TrackingInput,
    supervisor_parameters,
)
from dualarm_control.trajectory import check_leader_path, trajectory_from_parameters
from dualarm_control.verdict import DELTA_TOLERANCE, run_verdict
from dualarm_sim.plant import DualArmPlant, PlantConfig
from dualarm_sim.plant_state import PlantState
from dualarm_sim.plant_stepping import PlantStepping
from dualarm_sim.scenario_check import CELL_NODES, scenario_sections
from dualarm_sim.simulator_parameters import simulator_settings
from dualarm_sim.timing import TimingModel


def run_closed_loop(config: PlantConfig, trajectory, duration: float,
                    on_state: Callable[[PlantState], None] | None = None,
                    leader_gains: LeaderGains | None = None) -> dict[str, float]:
    """Run the loop for ``duration`` [s] of sim time from the default reset.

    :param trajectory: the leader's (``sample(t) -> JointSample``).
    :param on_state: called with every state, the first (t = 0) included.
    :return: the leader's largest required torque over its limit [1] and the steps run.
    """
    plant = DualArmPlant(config)
    plant.reset(trajectory.sample(0.0).q)
    leader = load_arm(config.leader_arm, 'leader_', base_placement=config.leader_base,
                      gravity=config.gravity)
    if config.leader_torque_limits is not None:
        leader.model.effortLimit = np.asarray(config.leader_torque_limits, dtype=float)
    follower = load_arm(config.follower_arm, 'follower_', base_placement=config.follower_base,
                        gravity=config.gravity)
    leader_law = LeaderController(leader, leader_gains or LeaderGains())
    follower_law = FollowerController(follower, config.dt)
    zero = np.zeros(6)
    state = plant.state
    steps = int(round(duration / config.dt))
    worst = 0.0
    for k in range(steps):
        if on_state is not None:
            on_state(state)
        arm_l, arm_f = state.arms['leader'], state.arms['follower']
        command = leader_law.update(arm_l.q, arm_l.qd, trajectory.sample(k * config.dt))
        worst = max(worst, float(np.max(np.abs(command.torque_required)
                                        / leader.torque_limits)))
        torque = follower_law.update(arm_f.q, arm_f.qd, arm_f.wrench, zero, zero).torque
        state = plant.step(command.torque, torque)
    if on_state is not None:
        on_state(state)
    return {'leader_torque_over_limit_max': worst, 'steps': steps}


# --- the whole graph in one loop: every node's core object, built from a scenario -------

NODES = tuple(node for _, node in CELL_NODES)
ROLES = ('leader', 'follower')


@dataclass(frozen=True)
class StepRecord:
    """What :func:`run_scenario` reports of one state the leader answered (state k)."""

    time: float                      # t_k [s]
    leader_ratio: float              # max_j |T1_j required| / limit_j [1]
    follower_ratio: float            # the same for the follower (its answer to k) [1]
    position_error: float            # eps of Eq. 24 [m]
    load_known: bool                 # Strategy 1 uses a known load
    handover: float                  # its share in what is sent [0, 1]
    compensation_active: bool
    estimate: object | None          # the estimate published at this step, if any


def scenario_values(path: str | Path) -> dict[str, dict[str, Any]]:
    """Return every node's ros__parameters of a scenario file (empty where absent).

    Read and checked as the starter reads it (scenario_check.scenario_sections: the cell's
    ``/**`` section included), so that the twin runs what the graph would.
    """
    sections = scenario_sections(path)
    return {node: dict(sections.get(node, {})) for node in NODES}


def run_values(values: Mapping[str, Mapping[str, Any]],
               control_period: float | None = None) -> dict[str, dict[str, Any]]:
    """Return every node's section with the run's ``control_period`` set on each.

    ``control_period`` None: the plant section's (or the default), as the starter does.
    """
    sections = {node: dict(values.get(node, {})) for node in NODES}
    if control_period is None:
        control_period = float(sections['plant_simulator'].get('control_period',
                                                               DEFAULT_CONTROL_PERIOD))
    for section in sections.values():
        section['control_period'] = float(control_period)
    return sections


class _Cell:
    """Every node's core object of one scenario, built as the nodes build them."""

    def __init__(self, values: Mapping[str, Mapping[str, Any]], strategy: str | None) -> None:
        plant_settings = simulator_settings(values['plant_simulator'])
        self.plant_settings = plant_settings
        self.period = plant_settings.control_period
        self.period_ns = to_nanoseconds(self.period)
        leader_values = resolve(LEADER_PARAMETERS, values['leader_position_controller'])
        follower_values = resolve(FOLLOWER_PARAMETERS, values['follower_force_controller'])
        supervisor_values = dict(values['compensation_supervisor'])
        if strategy is not None:
            supervisor_values['strategy'] = strategy
        supervisor_values = resolve(supervisor_parameters(), supervisor_values)
        estimator_values = resolve(estimator_parameters(), dict(values['load_estimator']))
        self.supervisor = Supervisor.from_parameters(supervisor_values)
        self.stream = EstimationStream.from_parameters(estimator_values)
        self.bound = float(leader_values['position_error_bound'])     # delta [m]
        self.trajectory = trajectory_from_parameters(leader_values)
        self.start = float(leader_values['trajectory_start'])
        self.leader_law = LeaderController.from_parameters(leader_values)
        self.follower_law = FollowerController.from_parameters(follower_values)
        self.leader, self.follower = self.leader_law.arm, self.follower_law.arm
        self.follower_period = StepPeriod(self.period)
        self.timeouts = {'leader': float(leader_values['feedforward_timeout']),
                         'follower': float(follower_values['compensation_timeout'])}


def run_scenario(values: Mapping[str, Mapping[str, Any]], duration: float | None = None,
                 strategy: str | None = None,
                 on_step: Callable[[StepRecord], None] | None = None,
                 control_period: float | None = None, timing: TimingModel | None = None,
                 seed: int = 0) -> dict[str, Any]:
    """Run a scenario's graph in one Python loop: lockstep exactly, or under a timing model.

    Each node's core object is built from its section exactly as the node builds it
    (parameter specs, checks and defaults included), with the run's ``control_period``
    (default: the plant section's) on every node, as the starter sets it. Which inputs a
    step uses follows the exchange protocol (dualarm_control/exchange.py) at the wall
    times of ``timing`` (:class:`dualarm_sim.timing.TimingModel`, sampled with ``seed``):
    the plant steps at its ticks with each arm's newest command that has come
    (CommandChoice), a controller takes the newest supervisor output older than its state
    that has come by the time it reads (PreviousStepInput), a node answers the newest state
    only, and the plant's protective stop watches every step (dualarm_sim/safety.py). With
    ``timing`` None (:meth:`TimingModel.zero`: every answer at once) this is the lockstep
    graph to the bit: per state k the leader answers with the supervisor's feed-forward of
    step k-1, the follower with its wrench of step k-1, the supervisor computes step k, the
    estimator takes sample k and publishes when due (the supervisor uses a converged
    estimate after its latency), and the plant steps. Under a realtime model an estimate
    is returned at the sample it is due at, as in the graph, and reaches the supervisor
    at the state it was returned at. No rclpy.

    :return: summary figures (see the keys) of the run, its verdict included.
    """
    values = run_values(values, control_period)
    cell = _Cell(values, strategy)
    if timing is None:
        timing = TimingModel.zero(cell.period)
    duration = cell.plant_settings.duration if duration is None else duration
    check_leader_path(cell.trajectory, cell.start, duration,
                      cell.leader.position_limits if cell.plant_settings.safety.joint_limits
                      else None)
    steps = int(round(duration / cell.period))
    return _Run(cell, timing, steps, seed, on_step).run()


class _Run:
    """One run of a :class:`_Cell`: events in wall-time order (see run_scenario).

    The plant is stepped by the plant node's core (:class:`PlantStepping`) at the events'
    wall times.
    """

    def __init__(self, cell: _Cell, timing: TimingModel, steps: int, seed: int,
                 on_step: Callable[[StepRecord], None] | None) -> None:
        self.cell, self.steps, self.on_step = cell, steps, on_step
        self.schedule = timing.schedule(steps + 1, seed)
        self.now = 0.0                              # the wall time of the present event
        # the plant node's core, on this run's wall clock
        self.stepping = PlantStepping(replace(cell.plant_settings, duration=steps * cell.period),
                                      clock=lambda: self.now)
        self.inputs = {role: PreviousStepInput(cell.period_ns, cell.timeouts[role], False)
                       for role in ROLES}
        self.states: dict[int, PlantState] = {0: self.stepping.plant.state}
        self.tracking: dict[int, tuple] = {}        # the leader's answer to state k
        self.estimates: list = []                   # returned, not yet offered
        self._estimate_now = None                   # returned at the newest sample
        self.stepped = 0                            # the plant's newest state
        self.finished = False
        self.summary = {'leader_torque_over_limit_max': 0.0,
                        'follower_torque_over_limit_max': 0.0,
                        'leader_position_error_max_m': 0.0, 'load_known_at_s': None,
                        'leader_torque_over_limit_max_load_known': 0.0,
                        'leader_position_error_max_m_load_known': 0.0, 'steps': steps,
                        'final_estimate': None, 'answered': dict.fromkeys(ROLES, 0),
                        'late': dict.fromkeys(ROLES, 0), 'missing': dict.fromkeys(ROLES, 0),
                        'steps_at_limit': dict.fromkeys(ROLES, 0),
                        'supervisor_steps': 0, 'compensation_active_steps': 0,
                        'steps_past_bound': 0,
                        'protective_stop': None, 'control_period': cell.period}
        self._follower_ratio: dict[int, float] = {}
        self._leader_ratio: dict[int, float] = {}
        self._oldest = 0                            # the oldest state kept
        # the arms' torque limits, read once (ArmModel.torque_limits makes a new array)
        self._limits = {'leader': cell.leader.torque_limits,
                        'follower': cell.follower.torque_limits}

    def events(self) -> list[tuple[float, int, int, str]]:
        """Return every event of the run, (wall time, state k, order, kind), sorted.

        At equal times, older states first, and for one state lockstep's order: the
        plant's step to it, the estimator's sample, the leader's answer, the follower's,
        the supervisor's step (each node's read of its inputs, then its output's arrival).
        """
        s = self.schedule
        events = []
        for k in range(self.steps + 1):
            if k > 0:
                events.append((s.published[k], k, 0, 'tick'))
            if k == self.steps:
                break
            events.append((s.published[k], k, 1, 'sample'))
            for order, node in enumerate(('leader', 'follower', 'supervisor')):
                for offset, kind, when in ((2, 'read', s.read[node][k]),
                                           (3, 'arrive', s.answer[node][k])):
                    if math.isfinite(when):
                        events.append((when, k, 2 * order + offset, f'{node}_{kind}'))
        events.sort()
        return events

    def run(self) -> dict[str, Any]:
        """Run every event; return the summary."""
        outputs: dict[tuple[str, int], Any] = {}
        reads = {'leader_read': ('leader', self._leader),
                 'follower_read': ('follower', self._follower),
                 'supervisor_read': ('supervisor', self._supervisor)}
        arrivals = {f'{node}_arrive': node for node in ('leader', 'follower', 'supervisor')}
        for when, k, _, kind in self.events():
            if self.finished:
                break
            if kind == 'tick':
                self._tick(k, when)
            elif kind == 'sample':
                self._sample(k)
            elif kind in reads:
                node, answer = reads[kind]
                if node != 'supervisor' and self.stepped > k:
                    continue          # state k+1 came before the arm took k: not answered
                outputs[(node, k)] = answer(k, when)
            else:
                key = (arrivals[kind], k)
                if key in outputs:
                    self._arrive(key[0], k, when, outputs.pop(key))
        counters = self.stepping.counters       # the plant's counts, as /sim/status says
        for role in ROLES:
            self.summary['missing'][role] = counters[f'{role}_missed']
            self.summary['late'][role] = counters[f'{role}_late']
        self.summary['steps_at_limit'] = dict(self.stepping.safety.saturated_steps)
        _verdict_inputs(self.summary, self.cell)
        self.summary['load_estimate_error'] = _estimate_error(self.summary['final_estimate'],
                                                              self.stepping.plant)
        return self.summary

    # --- the nodes ------------------------------------------------------------------------
    def _leader(self, k: int, now: float):
        cell, state = self.cell, self.states[k]
        stamp = k * cell.period_ns
        arm = state.arms['leader']
        desired = cell.trajectory.sample(stamp * 1e-9 - cell.start)
        feedforward = self.inputs['leader'].for_state(stamp, now)[0]
        wrench = (None if feedforward is None else in_frame(
            feedforward, cell.leader.placement(arm.q, cell.leader.sensor_frame)))
        command = cell.leader_law.update(arm.q, arm.qd, desired, wrench)
        self._leader_figures(k, command)
        return command, desired

    def _follower(self, k: int, now: float):
        cell, state = self.cell, self.states[k]
        stamp = k * cell.period_ns
        arm = state.arms['follower']
        compensation = self.inputs['follower'].for_state(stamp, now)[0]
        wrench = (np.zeros(6) if compensation is None else in_frame(
            compensation, cell.follower.placement(arm.q, cell.follower.sensor_frame)))
        output = cell.follower_law.update(arm.q, arm.qd, arm.wrench, np.zeros(6), wrench,
                                          cell.follower_period.advance(stamp))
        ratio = float(np.max(np.abs(output.torque_required) / self._limits['follower']))
        self._follower_ratio[k] = ratio
        if self._counts(k):
            self.summary['follower_torque_over_limit_max'] = max(
                self.summary['follower_torque_over_limit_max'], ratio)
        return output

    def _supervisor(self, k: int, now: float):
        if k not in self.tracking or k not in self.states or self._overflowed(k, now):
            return None     # the leader never answered state k, or its queue dropped it
        cell, state = self.cell, self.states[k]
        while self.estimates and self.estimates[0][0] <= now:
            _, estimate = self.estimates.pop(0)
            cell.supervisor.offer_load(estimate.stamp_ns, KnownLoad(
                estimate.mass, estimate.com, estimate.inertia))
        command, desired = self.tracking[k]
        arm_l, arm_f = state.arms['leader'], state.arms['follower']
        output = cell.supervisor.step(SupervisorInputs(
            k * cell.period_ns, arm_l.q, arm_l.qd, desired.q, desired.qd,
            TrackingInput(command.position_error, command.torque_required,
                          cell.leader.torque_limits, command.at_limit),
            arm_f.q, arm_f.qd, arm_f.wrench, arm_l.wrench))
        self._record(k, command, output)
        return output

    def _overflowed(self, k: int, now: float) -> bool:
        """Whether the supervisor's queue dropped the leader's answer to k unread.

        It keeps the newest SUPERVISOR_INPUT_DEPTH of them: the answer to state
        k + depth came before it read k's.
        """
        later = k + SUPERVISOR_INPUT_DEPTH
        return later in self.tracking and self.schedule.answer['leader'][later] <= now

    def _sample(self, k: int) -> None:
        cell, state, summary = self.cell, self.states[k], self.summary
        stamp = k * cell.period_ns
        arm_l, arm_f = state.arms['leader'], state.arms['follower']
        estimate = self._estimate_now = None
        for name, value in (('leader_state', (arm_l.q, arm_l.qd)),
                            ('follower_state', (arm_f.q, arm_f.qd)),
                            ('leader_wrench', arm_l.wrench),
                            ('follower_wrench', arm_f.wrench)):
            estimate = cell.stream.offer(stamp, name, value) or estimate
        if estimate is not None:
            summary['final_estimate'] = estimate
            self._estimate_now = estimate
            if estimate.status == CONVERGED and estimate.consistent:
                self.estimates.append((self.schedule.published[k], estimate))

    def _arrive(self, node: str, k: int, now: float, output) -> None:
        stamp = k * self.cell.period_ns
        if node == 'leader':
            command, desired = output
            self.tracking[k] = output
            self.stepping.references.add(stamp, desired.q, desired.qd)
            self.stepping.choice.offer('leader', stamp, command.torque, now)
            self.summary['answered']['leader'] += 1
        elif node == 'follower':
            self.stepping.choice.offer('follower', stamp, output.torque, now)
            self.summary['answered']['follower'] += 1
        elif output is not None:
            for role, wrench in (('leader', output.leader_wrench),
                                 ('follower', output.follower_wrench)):
                self.inputs[role].add(stamp, wrench, now)

    # --- the plant --------------------------------------------------------------------
    def _tick(self, k: int, now: float) -> None:
        """Step the plant from state k-1 to state k at wall time ``now``, as the node does."""
        stepping = self.stepping
        self.now = now
        tripped, commands = stepping.protect(stepping.realtime_commands())
        if tripped is not None:
            self.summary['protective_stop'] = tripped.as_dict()
        stepping.advance(commands)
        states = self.states
        states[k] = stepping.plant.state
        self.stepped = k
        while self._oldest < k - 64:        # keep the states from k - 64 on
            states.pop(self._oldest, None)
            self._oldest += 1
        if stepping.end() is not None and stepping.safety.stop is not None:
            self.finished = True    # the stop's hold is over (at the duration, late answers
            #                         to earlier states still come: the events run out)

    # --- the summary ------------------------------------------------------------------
    def _counts(self, k: int) -> bool:
        """Whether state k counts in the figures: before a protective stop, if any."""
        stop = self.stepping.safety.stop
        return stop is None or k < stop.step

    def _leader_figures(self, k: int, command) -> None:
        """Count the leader's answer to state k in the figures (the graph's /leader/tracking)."""
        cell, summary = self.cell, self.summary
        ratio = float(np.max(np.abs(command.torque_required) / self._limits['leader']))
        self._leader_ratio[k] = ratio
        if not self._counts(k):
            return
        summary['leader_torque_over_limit_max'] = max(summary['leader_torque_over_limit_max'],
                                                      ratio)
        summary['leader_position_error_max_m'] = max(summary['leader_position_error_max_m'],
                                                     command.error_norm)
        summary['steps_past_bound'] += command.error_norm > cell.bound * (1.0 + DELTA_TOLERANCE)

    def _record(self, k: int, command, output) -> None:
        """Count the supervisor's step k (Strategies 1 and 2) and report its record."""
        cell, summary = self.cell, self.summary
        step = output.strategy1
        record = StepRecord(
            k * cell.period_ns * 1e-9, self._leader_ratio.get(k, 0.0),
            self._follower_ratio.get(k, 0.0), command.error_norm,
            bool(step is not None and step.share is not None),
            step.handover if step is not None else 0.0,
            bool(output.compensation is not None and output.compensation.active),
            self._estimate_now)
        if self._counts(k):
            summary['supervisor_steps'] += 1
            summary['compensation_active_steps'] += record.compensation_active
            if record.load_known:
                if summary['load_known_at_s'] is None:
                    summary['load_known_at_s'] = record.time
                summary['leader_torque_over_limit_max_load_known'] = max(
                    summary['leader_torque_over_limit_max_load_known'], record.leader_ratio)
                summary['leader_position_error_max_m_load_known'] = max(
                    summary['leader_position_error_max_m_load_known'],
                    record.position_error)
        if self.on_step is not None:
            self.on_step(record)


def _estimate_error(estimate, plant: DualArmPlant) -> dict[str, float] | None:
    """Return the final estimate's errors against the plant's truth (None: no estimate).

    Those of :func:`estimate_errors`, the mass error in the estimate's own standard
    deviations (what a user trusts it by) and its status.
    """
    if estimate is None or not estimate.mass > 0:
        return None
    mass, com, inertia, _ = plant.true_load_parameters('follower')
    errors = estimate_errors(estimate.mass, estimate.com, estimate.inertia, mass, com, inertia)
    std = float(estimate.std[0])
    errors['mass_error_in_std'] = abs(estimate.mass - mass) / std if std > 0 else float('inf')
    errors['status'] = STATUS_NAMES[estimate.status]
    return errors


def _verdict_inputs(summary: dict[str, Any], cell: _Cell) -> None:
    """Add the verdict (dualarm_control/verdict.py) to ``summary``."""
    summary['verdict'] = run_verdict(
        summary['leader_position_error_max_m'], cell.bound,
        summary['leader_torque_over_limit_max'], summary['steps_at_limit'],
        summary['protective_stop'],
        time_past_bound=summary['steps_past_bound'] * cell.period)
