"""The supervisor's per-step wrench as a controller uses it: state k takes step k-1's.

Both controllers get a wrench from compensation_supervisor every step (the follower its
compensating or distributed wrench, the leader its feed-forward share), computed from
state k-1 and published stamped t_{k-1}: the design's one-period delay, as on a real bus.

- ``wait`` (lockstep): state k is answered only once the wrench stamped t_{k-1} is in, so
  that a run does not depend on scheduling; after ``timeout`` wall seconds without it the
  state is answered without (zero), with a warning, and the input counts as lost: states
  are answered at once (with the newest fresh wrench, if any) until a wrench comes again,
  so that a dead supervisor slows no step. State 0 has no previous step.
- otherwise (realtime): the newest wrench older than state k, if it arrived within
  ``timeout``; a stale one counts as none.
"""

from __future__ import annotations

import time

from geometry_msgs.msg import WrenchStamped

from dualarm_control.nodes import conversions

KEEP_STEPS = 4   # wrenches older than this many steps before the newest are dropped


class PreviousStepWrench:
    """Wrenches of one input by stamp, and the one that a state uses."""

    def __init__(self, step_ns: int, timeout: float, wait: bool, logger, topic: str) -> None:
        """``step_ns``: the control period [ns]; ``timeout`` [s] of wall time."""
        self.step_ns, self.timeout, self.wait = step_ns, timeout, wait
        self._logger, self._topic = logger, topic
        self._wrenches: dict[int, tuple[WrenchStamped, float]] = {}
        self._deferred_since: float | None = None
        self.timeouts = 0
        self.lost = False          # timed out: not waited for until a wrench comes again

    def add(self, msg: WrenchStamped) -> None:
        """Keep a (checked) wrench under its stamp."""
        stamp = conversions.stamp_to_nanoseconds(msg.header.stamp)
        if self.lost:
            self.lost = False
            self._logger.info(f'{self._topic} is back: waiting for it again')
        self._wrenches[stamp] = (msg, time.monotonic())
        for old in [s for s in self._wrenches if s < stamp - KEEP_STEPS * self.step_ns]:
            del self._wrenches[old]

    def for_state(self, stamp: int) -> tuple[WrenchStamped | None, bool]:
        """Return the wrench that state ``stamp`` [ns] uses (None: zero) and whether to wait."""
        now = time.monotonic()
        previous = stamp - self.step_ns
        if self.wait and stamp > 0 and not self.lost:
            if previous in self._wrenches:
                self._deferred_since = None
                return self._wrenches[previous][0], False
            if self._deferred_since is None:
                self._deferred_since = now
            if now - self._deferred_since < self.timeout:
                return None, True
            self.timeouts += 1
            self.lost = True
            self._logger.warning(f'no {self._topic} for the previous step within '
                                 f'{self.timeout:g} s: answering without it until it '
                                 'comes again')
            self._deferred_since = None
            return None, False
        return self.newest_before(stamp), False

    def diagnostics(self) -> dict:
        """Return this input's state for the node's /diagnostics: lost (answered without)."""
        return {f'{self._topic} lost': self.lost, f'{self._topic} timeouts': self.timeouts}

    def forget(self) -> None:
        """Drop every wrench (time started again: a restarted plant)."""
        self._wrenches.clear()
        self._deferred_since = None

    def newest_before(self, stamp: int) -> WrenchStamped | None:
        """Return the newest wrench older than ``stamp`` if it is fresh, else None."""
        older = [s for s in self._wrenches if s < stamp]
        if not older:
            return None
        msg, received = self._wrenches[max(older)]
        return msg if time.monotonic() - received <= self.timeout else None
