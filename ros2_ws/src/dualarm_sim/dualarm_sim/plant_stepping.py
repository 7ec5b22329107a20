"""The simulated cell's stepping, without ROS: which commands each plant step applies.

:class:`PlantStepping` is the core of the plant_simulator node. State k is stamped
t_k = k ``control_period``, a whole number of physics steps ``dt`` over which the commands
are held. Which commands a step uses is the exchange protocol
(dualarm_control/exchange.py), by ``clock_mode``:

- ``lockstep``: the plant steps from state k once both effort commands stamped t_k are in
  (LockstepGate): one exchange a step, and a run that depends on its inputs alone. It
  starts at the first complete pair of commands; afterwards a command missing for
  ``lockstep_timeout`` wall seconds makes that arm's drives hold, and the step is taken
  (counted as missed). A state no one answered is sent again every RESEND_PERIOD, for
  nodes that join late.
- ``realtime``: the plant steps on a wall-clock timer of ``control_period`` with each
  arm's newest command by stamp (CommandChoice); one that does not answer the state
  before the step is counted late, and none within ``command_timeout`` makes that arm's
  drives hold (counted missing).

A command with a stamp from the future is refused (:meth:`PlantStepping.refusal`); the
node counts it rejected, as one it could not convert, and never applies it.

The protective stop (dualarm_sim/safety.py: the leader's following error, a drive held at
its torque limit, the grasp wrenches, a non-finite state; bounds ``safety_*``) holds both
arms' drives whatever comes, and ends the run ``safety_stop_time`` later.

Wall times come from ``clock`` (the steady clock by default), in seconds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import math
import time

import numpy as np

from dualarm_control.config import ConfigError
from dualarm_control.exchange import CommandChoice, LockstepGate, to_nanoseconds
from dualarm_sim.drives import HoldingDrives
from dualarm_sim.physics import make_plant
from dualarm_sim.plant import ARM_ROLES
from dualarm_sim.safety import ProtectiveStop, References, SafetyMonitor
from dualarm_sim.simulator_parameters import SimulatorSettings
from dualarm_sim.timing import TimingRecord

RESEND_PERIOD = 0.25   # [s] wall time between resends of an unanswered lockstep state
PERIODS_KEPT = 1 << 20  # step periods kept for their percentiles without a duration
REFERENCES_KEPT = 8     # the leader's newest references, by stamp
Commands = dict[str, np.ndarray | None]   # per arm, its effort [N m]; None: the drives hold


@dataclass(frozen=True)
class LockstepPoll:
    """What the lockstep resend timer does: take a step without ``missing`` arms, or resend.

    ``waited``: how long the step waited for them [s]; ``commands``: the step's (None
    where missing); ``resend``: send the present state again (unanswered for
    RESEND_PERIOD, or state 0 before the start); ``waiting``: what the plant waits for
    now, for /diagnostics (None: as it was).
    """

    missing: list[str] = field(default_factory=list)
    waited: float = 0.0
    commands: Commands | None = None
    resend: bool = False
    waiting: str | None = None


class PlantStepping:
    """The plant, its drives and its protective stop, stepped by the exchange protocol.

    Counts per arm (``counters``): commands rejected, stale (lockstep: answering an older
    state), late (realtime: answering an older state), missed (none in time: the drives
    held) and at_limit (steps whose command was at its limit or beyond); and the
    wall-clock period between steps.
    """

    def __init__(self, params: SimulatorSettings,
                 clock: Callable[[], float] = time.monotonic) -> None:
        """Build and place the plant; ConfigError naming the parameter that cannot be."""
        self.params = params
        try:
            self.plant = make_plant(params.plant)
        except ConfigError:
            raise
        except (ValueError, KeyError, FileNotFoundError) as error:
            raise ConfigError(f'cannot build the plant: {error}') from error
        arms = self.plant.arms
        for name, role in (('leader_initial_q', 'leader'),
                           ('follower_initial_q_guess', 'follower')):
            value = (params.leader_initial_q if role == 'leader'
                     else params.plant.follower_q_guess)
            if value is not None and len(value) != arms[role].nq:
                raise ConfigError(f'parameter {name!r} needs {arms[role].nq} values, got '
                                  f'{len(value)}')
        self.residual = self.plant.reset(np.asarray(params.leader_initial_q))
        if self.residual > 1e-6:
            raise ConfigError(f'the follower cannot close the chain from leader_initial_q: '
                              f'inverse kinematics residual {self.residual:.3g} (> 1e-6); '
                              'check the bases, the grasps or follower_initial_q_guess')
        self._clock = clock
        self._dt_ns = to_nanoseconds(params.plant.dt)
        self._substeps = params.substeps
        # the state at t = duration (in control periods): the plant stops stepping there
        self._last_step = (round(params.duration / params.control_period)
                           if params.duration else None)
        self.gate = LockstepGate(ARM_ROLES, params.lockstep_timeout)
        self.choice = CommandChoice(ARM_ROLES, params.command_timeout)
        self.safety = SafetyMonitor(params.safety, {role: arms[role] for role in ARM_ROLES})
        self.references = References(REFERENCES_KEPT)
        self.period_ns = self._dt_ns * self._substeps
        self.timing = TimingRecord(self._last_step + 1 if self._last_step else 0)
        self.drives = HoldingDrives(arms, params.hold)
        self.counters = {f'{role}_{kind}': 0 for role in ARM_ROLES
                         for kind in ('rejected', 'stale', 'late', 'missed', 'at_limit')}
        self.running = params.autostart  # false until start() when not autostart
        self.finished = False
        self.last_step_wall = clock()
        self.start_wall = self.last_step_wall
        self._periods = [0, 0.0, 0.0, math.inf, 0.0]   # count, sum, sum of squares, min, max
        # every step period [s] for its percentiles, preallocated (the newest PERIODS_KEPT
        # when the run has no duration)
        self._period_values = np.zeros(self._last_step or PERIODS_KEPT)

    @property
    def step(self) -> int:
        """Return the index k of the plant's present state (in control periods)."""
        return self.plant.state.step // self._substeps

    def state_stamp(self) -> int:
        """Return the present state's stamp t_k [ns]."""
        return self.plant.state.step * self._dt_ns

    def stop_text(self) -> str:
        """Return the protective stop in words ('none' before one)."""
        stop = self.safety.stop
        return 'none' if stop is None else f'{stop.reason} at {stop.time:.3f} s'

    def diagnostics(self) -> dict:
        """Return the step, the counters and the protective stop, for /diagnostics."""
        return {'step': self.step, **self.counters, 'protective_stop': self.stop_text()}

    def start(self) -> bool:
        """Start stepping (autostart false): answers to state 0 from before are dropped.

        :return: False if it was running already.
        """
        if self.running:
            return False
        self.running = True
        self.last_step_wall = self.start_wall = self._clock()
        self.gate.restart(self.start_wall)
        self.choice.reset()
        return True

    # --- inputs ------------------------------------------------------------------------
    def refusal(self, stamp: int) -> str | None:
        """Return why a command stamped ``stamp`` [ns] is refused (from the future), or None."""
        now = self.state_stamp()
        if stamp > now:
            return (f'stamp {stamp * 1e-9:.6f} s is ahead of the plant '
                    f'({now * 1e-9:.6f} s)')
        return None

    def rejected(self, role: str) -> None:
        """Count a command of ``role`` that was rejected."""
        self.counters[f'{role}_rejected'] += 1

    def offer(self, role: str, stamp: int, effort: np.ndarray) -> Commands | None:
        """Take arm ``role``'s checked command stamped ``stamp`` [ns], effort [N m].

        :return: the step's commands when the step is due (lockstep: both for t_k are in),
            else None (realtime: the timer steps; lockstep before the start: dropped).
        """
        if self.params.clock_mode == 'realtime':
            now = self._clock()
            if self.running:
                self.timing.note(role, stamp // self.period_ns, now)
            self.choice.offer(role, stamp, effort, now)
            return None
        if not self.running:
            return None
        due = self.gate.offer(role, stamp, effort, self.state_stamp())
        if due is None:
            self.counters[f'{role}_stale'] += 1
        elif due:
            return self.gate.take(self._clock())
        return None

    def note(self, name: str, stamp: int) -> None:
        """Note when the leader's tracking or the supervisor's wrench stamped ``stamp`` came."""
        if self.running:
            self.timing.note(name, stamp // self.period_ns, self._clock())

    def note_published(self) -> None:
        """Note when the present state was published (once running)."""
        if self.running:
            self.timing.note('published', self.step, self._clock())

    # --- stepping ----------------------------------------------------------------------
    def poll(self) -> LockstepPoll:
        """Lockstep: take the step without the arms overdue (counted missed), or say resend.

        Before the start, state 0 goes out every RESEND_PERIOD: every node answers it, and
        a starter that has heard every node's answer knows that all data paths are up.
        """
        if not self.running:
            return LockstepPoll(resend=True)
        now = self._clock()
        waiting = None
        if not self.gate.started:               # step 0 waits for both arms' first answer
            waiting = (f'effort commands from {", ".join(self.gate.missing())} '
                       '(lockstep: step 0 is taken once both arms answer it)')
        missing = self.gate.overdue(now)
        if missing:
            waited = now - self.gate.last_step
            for role in missing:
                self.counters[f'{role}_missed'] += 1
            return LockstepPoll(missing, waited, self.gate.take(now), waiting=(
                f'effort commands from {", ".join(missing)} (lockstep: a step waits '
                'lockstep_timeout for both, then holds)'))
        return LockstepPoll(resend=now - self.last_step_wall > RESEND_PERIOD, waiting=waiting)

    def realtime_commands(self) -> Commands:
        """Realtime: return each arm's newest command (None: hold), counting late and missed."""
        now, stamp = self._clock(), self.state_stamp()
        commands = {}
        for role in ARM_ROLES:
            commands[role], kind, _ = self.choice.choose(role, stamp, now)
            if kind == CommandChoice.MISSING:
                self.counters[f'{role}_missed'] += 1
            elif kind == CommandChoice.LATE:
                self.counters[f'{role}_late'] += 1
        return commands

    def protect(self, commands: Commands) -> tuple[ProtectiveStop | None, Commands]:
        """Check the state and ``commands`` for the protective stop.

        :return: the stop if this check tripped it, and the commands to apply (once
            tripped, both arms hold whatever came).
        """
        stamp = self.state_stamp()
        tripped = self.safety.check(stamp * 1e-9, self.step, self.plant.state, commands,
                                    self.references.at(stamp))
        if self.safety.tripped:
            commands = dict.fromkeys(ARM_ROLES)
        return tripped, commands

    def distrust(self, reason: str) -> ProtectiveStop | None:
        """Stop the arms at the present state for ``reason`` (a command nobody can trust).

        :return: the stop if this call tripped it.
        """
        return self.safety.trip(self.state_stamp() * 1e-9, self.step, reason)

    def advance(self, commands: Commands) -> dict[str, bool]:
        """Step the plant one control period with ``commands`` (holding where None).

        :return: the arms whose drives began (True) or ended (False) holding.
        """
        efforts, changes = self.drives.efforts(self.plant.state, commands)
        for role in ARM_ROLES:        # commands at their limit, the protective stop's count
            self.counters[f'{role}_at_limit'] = self.safety.saturated_steps[role]
        self.plant.advance(efforts['leader'], efforts['follower'], self._substeps)
        now = self._clock()
        if self.step > 1:                      # the first step follows /sim/start
            period = now - self.last_step_wall
            stats = self._periods
            stats[0] += 1
            stats[1] += period
            stats[2] += period * period
            stats[3] = min(stats[3], period)
            stats[4] = max(stats[4], period)
            values = self._period_values
            values[(stats[0] - 1) % len(values)] = period
        self.last_step_wall = now
        return changes

    def end(self) -> str | None:
        """Return why the run ends at the present state (and mark it finished), or None."""
        stop = self.safety.stop
        if stop is not None and self.state_stamp() * 1e-9 >= (
                stop.time + self.params.safety.stop_time - 1e-12):
            self.finished = True
            return (f'protective stop ({stop.reason}): the drives held '
                    f'{self.params.safety.stop_time:g} s, stopped stepping')
        if self._last_step is not None and self.step >= self._last_step:
            self.finished = True
            return f'reached duration {self.params.duration:g} s: stopped stepping'
        return None

    # --- the status --------------------------------------------------------------------
    def status(self) -> dict:
        """Return what /sim/status says (JSON-ready).

        The physics, the clock mode, the control period, the step, whether it runs
        (started) and whether it finished, the protective stop (reason, time, step, or
        None), the counters, the leader's largest following error seen, and the wall-clock
        period between steps (count, mean, std, min, max, p50, p99, and p50 and p99 of its
        deviation from the control period, ``deviation_p50`` and ``deviation_p99`` [s];
        kept in an array preallocated for the run) with the wall time from the start to
        that step: what a run achieved in ``realtime``, where ``timing`` holds what
        :func:`dualarm_sim.timing.fit` reads.
        """
        stop = self.safety.stop
        count, total, squares, low, high = self._periods
        mean = total / count if count else 0.0
        period = {'count': count, 'mean': mean,
                  'std': math.sqrt(max(squares / count - mean * mean, 0.0)) if count else 0.0,
                  'min': low if count else 0.0, 'max': high, **self._period_percentiles()}
        return {
            'physics': self.params.plant.physics,
            'clock_mode': self.params.clock_mode, 'dt': self.params.plant.dt,
            'control_period': self.params.control_period,
            'step': self.step, 'running': self.running, 'finished': self.finished,
            'protective_stop': None if stop is None else stop.as_dict(),
            'position_error_max_m': self.safety.position_error_max,
            'counters': self.counters,
            'timing': (self.timing.status(self._period_values[:min(count, len(
                self._period_values))]) if self.params.clock_mode == 'realtime' else None),
            'step_period_s': period, 'wall_time_s': self.last_step_wall - self.start_wall,
        }

    def _period_percentiles(self) -> dict[str, float]:
        """Return p50 and p99 of the step period and of its deviation from the period [s]."""
        periods = self._period_values[:min(self._periods[0], len(self._period_values))]
        if not len(periods):
            return {'p50': 0.0, 'p99': 0.0, 'deviation_p50': 0.0, 'deviation_p99': 0.0}
        p50, p99 = np.percentile(periods, (50, 99)).tolist()
        d50, d99 = np.percentile(np.abs(periods - self.params.control_period),
                                 (50, 99)).tolist()
        return {'p50': p50, 'p99': p99, 'deviation_p50': d50, 'deviation_p99': d99}
