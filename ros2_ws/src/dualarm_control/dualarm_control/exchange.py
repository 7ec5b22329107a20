"""The exchange protocol of the cell: which inputs a node's step uses, and when it steps.

No ROS here: the nodes call it with the stamps [ns] of their messages and the wall time
[s] they read; the twin (``dualarm_sim/closed_loop.py``) calls it with the wall times of
its timing model, so that the graph and the twin follow the same rules.

One exchange (the design's control step), every ``control_period``: the plant publishes
state k stamped t_k; every loop node answers with its output stamped t_k, computed from
state k and the supervisor's output of step k-1; the plant integrates from t_k to t_k+1
with the commands that answer state k (``control_period / dt`` physics steps of ``dt``,
the commands held between them).

- ``lockstep``: every state is answered, in order; a controller with a supervisor waits
  for its output of step k-1 (:class:`PreviousStepInput` with ``wait``); the plant steps
  once both commands for state k are in. A run is a function of its inputs alone.
- ``realtime``: nobody waits. A node answers the newest state it has and drops older ones
  unanswered (its loop inputs keep the newest message only); a controller takes the
  newest supervisor output older than its state, if it is fresh; the plant steps on its
  clock with, per arm, the command for the newest state it has answered
  (:class:`CommandChoice`), and counts the steps that used an older one (late) or none.

A law that integrates or differentiates uses the period between the stamps of the steps
it took (:class:`StepPeriod`): in lockstep that is the control period, to the bit; in real
time a dropped state makes it longer, and the law stays right.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from dualarm_control.config import ParameterSpec

NANOSECONDS = 1_000_000_000
KEEP_STEPS = 4        # PreviousStepInput: outputs older than this many steps are dropped
JOIN_KEEP = 100       # StampJoin: stamps that never complete, kept at most
# realtime: the newest messages a node keeps of each loop input (the rest are dropped
# unread): the arms one (the newest state), the supervisor a few, for its inputs come from
# two publishers (the plant's state, the leader's answer to it)
ARM_INPUT_DEPTH = 1
SUPERVISOR_INPUT_DEPTH = 4
Log = Callable[[str, str], None]     # (level 'info' | 'warning', text)
CLOCK_MODES = ('lockstep', 'realtime')
DEFAULT_CONTROL_PERIOD = 1e-3      # [s]


# what every node that takes loop inputs declares (nodes/health.py's NodeHealth does it)
INPUT_PARAMETERS = (
    ParameterSpec('one_publisher', True,
                  'refuse a loop input with more than one publisher (a stranger on the '
                  'domain: the plant stops the arms); false: take every message (a test '
                  'that injects them)'),
)
# the watchdog setting of a node whose inputs all come every step
WATCHDOG_PARAMETERS = (
    ParameterSpec('input_timeout', 0.5,
                  'an input silent this long (wall time) while the others come is stale [s]',
                  1e-3, 1e3),
)


def control_period_parameter() -> ParameterSpec:
    """Return the ``control_period`` spec every loop node declares (the starter sets it)."""
    return ParameterSpec(
        'control_period', DEFAULT_CONTROL_PERIOD,
        'the exchange period: a state comes and a command goes once per period, the same '
        "on every node of the cell (a whole number of the plant's dt) [s]", 1e-5, 1.0)


def clock_mode_parameter() -> ParameterSpec:
    """Return the ``clock_mode`` spec every loop node declares (the starter sets it)."""
    return ParameterSpec(
        'clock_mode', 'lockstep',
        "'lockstep': every state answered in order (the plant waits for the answers); "
        "'realtime': the newest state answered, older ones dropped, nobody waits",
        choices=CLOCK_MODES)


def to_nanoseconds(seconds: float) -> int:
    """Return ``seconds`` as whole nanoseconds."""
    return int(round(seconds * NANOSECONDS))


def stamp_nanoseconds(sec: int, nanosec: int) -> int:
    """Return a stamp's seconds and nanoseconds (builtin_interfaces/Time) as nanoseconds."""
    return sec * NANOSECONDS + nanosec


def substeps(control_period: float, dt: float) -> int:
    """Return the physics steps of ``dt`` in one ``control_period``; ValueError if not whole."""
    count = round(control_period / dt)
    if count < 1 or to_nanoseconds(count * dt) != to_nanoseconds(control_period):
        raise ValueError(f'control_period {control_period:g} s must be a whole number of the '
                         f'physics step dt {dt:g} s')
    return int(count)


class StepPeriod:
    """The time a law's step spans: from the stamp of the step before it [s].

    The first step (and a step after :meth:`reset`) spans the nominal period; so does one
    whose stamp does not advance (a state sent again).
    """

    def __init__(self, nominal: float) -> None:
        """``nominal``: the control period [s]."""
        if not nominal > 0:
            raise ValueError(f'the control period must be > 0 s, got {nominal!r}')
        self.nominal = float(nominal)
        self._last: int | None = None

    def advance(self, stamp_ns: int) -> float:
        """Return the period that ends at ``stamp_ns`` and take it as the last step."""
        last, self._last = self._last, stamp_ns
        if last is None or stamp_ns <= last:
            return self.nominal
        return (stamp_ns - last) / NANOSECONDS

    def reset(self) -> None:
        """Forget the last step (time started again)."""
        self._last = None


class PreviousStepInput:
    """The supervisor's output of step k-1 as a controller takes it for state k.

    Both controllers get a wrench from compensation_supervisor every step (the follower its
    compensating or distributed wrench, the leader its feed-forward share), computed from
    state k-1 and stamped t_{k-1}: the design's one-period delay, as on a real bus.

    - ``wait`` (lockstep): state k is answered only once the output stamped t_{k-1} is in,
      so that a run does not depend on scheduling; after ``timeout`` wall seconds without
      it the state is answered without (None: zero), with a warning, and the input counts
      as lost: states are answered at once (with the newest fresh output, if any) until one
      comes again, so that a dead supervisor slows no step. State 0 has no step before it.
    - otherwise (realtime): the newest output older than state k, if it arrived within
      ``timeout``; a stale one counts as none.
    """

    def __init__(self, step_ns: int, timeout: float, wait: bool, name: str = 'input',
                 log: Log | None = None) -> None:
        """``step_ns``: the control period [ns]; ``timeout`` [s] of wall time."""
        self.step_ns, self.timeout, self.wait = int(step_ns), float(timeout), bool(wait)
        self.name = name
        self._log = log or (lambda level, text: None)
        self._values: dict[int, tuple[Any, float]] = {}
        self._deferred_since: float | None = None
        self.timeouts = 0
        self.lost = False          # timed out: not waited for until an output comes again

    def add(self, stamp: int, value: Any, now: float) -> None:
        """Keep a (checked) output stamped ``stamp`` [ns], received at wall time ``now``."""
        if self.lost:
            self.lost = False
            self._log('info', f'{self.name} is back: waiting for it again')
        self._values[stamp] = (value, now)
        for old in [s for s in self._values if s < stamp - KEEP_STEPS * self.step_ns]:
            del self._values[old]

    def for_state(self, stamp: int, now: float) -> tuple[Any, bool]:
        """Return the output state ``stamp`` [ns] uses (None: zero) and whether to wait."""
        previous = stamp - self.step_ns
        if self.wait and stamp > 0 and not self.lost:
            if previous in self._values:
                self._deferred_since = None
                return self._values[previous][0], False
            if self._deferred_since is None:
                self._deferred_since = now
            if now - self._deferred_since < self.timeout:
                return None, True
            self.timeouts += 1
            self.lost = True
            self._log('warning', f'no {self.name} for the previous step within '
                                 f'{self.timeout:g} s: answering without it until it comes '
                                 'again')
            self._deferred_since = None
            return None, False
        return self.newest_before(stamp, now), False

    def newest_before(self, stamp: int, now: float) -> Any:
        """Return the newest output older than ``stamp`` if it is fresh, else None."""
        older = [s for s in self._values if s < stamp]
        if not older:
            return None
        value, received = self._values[max(older)]
        return value if now - received <= self.timeout else None

    def diagnostics(self) -> dict[str, Any]:
        """Return this input's state for a node's /diagnostics: lost (answered without)."""
        return {f'{self.name} lost': self.lost, f'{self.name} timeouts': self.timeouts}

    def forget(self) -> None:
        """Drop every output (time started again: a restarted plant)."""
        self._values.clear()
        self._deferred_since = None


class StampJoin:
    """The inputs of one step gathered by stamp: a step is due once all of a stamp are in.

    Each stamp is stepped once: an input of a stamp already stepped (or older) is ignored.
    With ``newest_only`` (realtime) a stamp is not stepped once its ``lead`` input (the one
    that comes last, which the step answers: the leader's tracking for the supervisor) has
    come for a newer stamp: a node does not compute an older step than one it could, and a
    backlog is dropped rather than answered late. Stamps that never complete are dropped
    when more than JOIN_KEEP are waiting, and when a newer stamp is stepped.
    """

    def __init__(self, names: Iterable[str], newest_only: bool = False,
                 lead: str | None = None) -> None:
        """``names``: the inputs of a step; ``lead``: one of them (default: any)."""
        self.names = tuple(names)
        self.newest_only = bool(newest_only)
        self.lead = lead
        self.reset()

    def reset(self) -> None:
        """Forget every input and the stamps stepped (time started again)."""
        self._inputs: dict[int, dict[str, Any]] = {}
        self.stepped: int | None = None      # the newest stamp stepped
        self.newest: int | None = None       # the newest stamp of the lead input
        self.skipped = 0                     # complete stamps not stepped: a newer one came

    def offer(self, stamp: int, name: str, value: Any) -> dict[str, Any] | None:
        """Take one input; return the step's inputs (by name) when ``stamp`` is due."""
        if (self.lead is None or name == self.lead) and (self.newest is None
                                                          or stamp > self.newest):
            self.newest = stamp
        if self.stepped is not None and stamp <= self.stepped:
            return None
        inputs = self._inputs.setdefault(stamp, {})
        inputs[name] = value
        if len(inputs) < len(self.names):
            if len(self._inputs) > JOIN_KEEP:
                for old in sorted(self._inputs)[:-JOIN_KEEP // 2]:
                    del self._inputs[old]
            return None
        for old in [s for s in self._inputs if s <= stamp]:
            del self._inputs[old]
        if self.newest_only and stamp < self.newest:
            self.skipped += 1
            return None
        self.stepped = stamp
        return inputs

    def pending(self, stamp: int) -> dict[str, Any]:
        """Return what has come of ``stamp`` so far (a copy)."""
        return dict(self._inputs.get(stamp, {}))


class CommandChoice:
    """Realtime plant: per arm, the command a step applies.

    The newest command by stamp is kept (not the last to arrive: a late one never replaces a
    newer one). A step from state k applies it if it arrived within ``timeout`` wall
    seconds: ``on_time`` when it answers state k, ``late`` when it answers an older state;
    else ``missing`` (None: the drives hold). Commands stamped after state k are refused by
    the caller (a stamp from the future).
    """

    ON_TIME, LATE, MISSING = 'on_time', 'late', 'missing'

    def __init__(self, roles: Iterable[str], timeout: float) -> None:
        """``timeout``: the age [s] after which a command is not applied."""
        self.timeout = float(timeout)
        self._newest: dict[str, tuple[int, Any, float] | None] = dict.fromkeys(roles)

    def offer(self, role: str, stamp: int, command: Any, now: float) -> None:
        """Keep ``command`` stamped ``stamp`` [ns] if it is the newest of ``role``'s."""
        newest = self._newest[role]
        if newest is None or stamp >= newest[0]:
            self._newest[role] = (stamp, command, now)

    def choose(self, role: str, state_stamp: int, now: float) -> tuple[Any, str, int | None]:
        """Return (command or None, on_time | late | missing, its stamp) for a step."""
        newest = self._newest[role]
        if newest is None or now - newest[2] > self.timeout:
            return None, self.MISSING, None if newest is None else newest[0]
        stamp, command, _ = newest
        return command, self.ON_TIME if stamp == state_stamp else self.LATE, stamp

    def reset(self) -> None:
        """Forget every command."""
        for role in self._newest:
            self._newest[role] = None


class LockstepGate:
    """Lockstep plant: the step from state k is taken once every arm's command for it is in.

    It starts at the first complete set; after that an arm silent for ``timeout`` wall
    seconds since the last step makes the step be taken without it (its drives hold).
    """

    def __init__(self, roles: Iterable[str], timeout: float) -> None:
        """``timeout`` [s] of wall time."""
        self.roles = tuple(roles)
        self.timeout = float(timeout)
        self.started = False
        self._pending: dict[str, Any] = {}
        self.last_step = 0.0            # wall time of the last step (or of the start)

    def offer(self, role: str, stamp: int, command: Any, state_stamp: int) -> bool | None:
        """Take ``role``'s command; return True when the step is due, None if it is stale."""
        if stamp < state_stamp:
            return None
        self._pending[role] = command
        if len(self._pending) == len(self.roles):
            self.started = True
            return True
        return False

    def overdue(self, now: float) -> list[str]:
        """Return the arms whose command has not come within the timeout (once started)."""
        if not self.started or now - self.last_step <= self.timeout:
            return []
        return [role for role in self.roles if role not in self._pending]

    def missing(self) -> list[str]:
        """Return the arms whose command for the step has not come yet."""
        return [role for role in self.roles if role not in self._pending]

    def take(self, now: float) -> dict[str, Any]:
        """Return the commands of the step (None where missing) and wait for the next."""
        commands = {role: self._pending.get(role) for role in self.roles}
        self._pending = {}
        self.last_step = now
        return commands

    def restart(self, now: float) -> None:
        """Drop what came before (the run starts now)."""
        self._pending = {}
        self.last_step = now
