"""The estimator's inputs and outputs over time: samples by stamp, estimates on schedule."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from dualarm_control.estimation.estimate import Estimate, Sample
from dualarm_control.estimation.online_estimator import LoadEstimator, estimator_from_parameters
from dualarm_control.exchange import to_nanoseconds


class EstimationStream:
    """Samples from four streams of inputs, and when to publish: the same live and offline.

    Inputs come one at a time as (stamp, name, value) with the names of :attr:`INPUTS`; once
    the four of a stamp are in they make one :class:`Sample`. One input may come late
    (a reader behind, a lost datagram repaired): a stamp waits for its last input while it
    is within PENDING_WINDOW_NS of data time of the newest input, so the sample is taken
    with the motion it belongs to; older incomplete stamps are dropped (an input that
    stopped). A stamp not newer than the last sample taken is a duplicate (an unstarted
    plant resends state 0) and is skipped.
    An estimate is due at the first sample and at every multiple of ``period_ns`` of data
    time after it. The node and scripts/estimate_from_bag.py both run this, so a bag
    replayed offline gives the live node's estimates.
    """

    INPUTS = ('leader_state', 'follower_state', 'leader_wrench', 'follower_wrench')
    PENDING_WINDOW_NS = 2_000_000_000    # [ns] how long in data time a stamp waits
    _PRUNE_AT = 64                       # incomplete stamps kept before the window is applied

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> EstimationStream:
        """Return the stream the estimator's checked parameters describe.

        What the node, the twin and the offline replay build: its estimator, published
        every ``publish_period``.
        """
        return cls(estimator_from_parameters(values), to_nanoseconds(values['publish_period']))

    def __init__(self, estimator: LoadEstimator, period_ns: int) -> None:
        """Wrap ``estimator``; publish every ``period_ns`` of data time [ns]."""
        if period_ns <= 0:
            raise ValueError(f'the publish period must be > 0 ns, got {period_ns}')
        self.estimator = estimator
        self.period_ns = int(period_ns)
        self.duplicates = 0
        self.reset()

    def reset(self) -> None:
        """Forget the inputs, the samples and the publish schedule."""
        self.estimator.reset()
        self._inputs: dict[int, dict[str, object]] = {}
        self._prune_at = self._PRUNE_AT
        self._taken: int | None = None
        self._next: int | None = None
        self._returned: int | None = None               # samples of the last one returned

    def offer(self, stamp_ns: int, name: str, value) -> Estimate | None:
        """Take one input; return the estimate when one is due, else None.

        ``value``: (q, qd) for a state, the (6,) reading for a wrench.
        """
        inputs = self._inputs.setdefault(stamp_ns, {})
        inputs[name] = value
        if len(inputs) < len(self.INPUTS):
            if len(self._inputs) > self._prune_at:   # stamps that may never complete
                oldest = max(self._inputs) - self.PENDING_WINDOW_NS
                for old in [s for s in self._inputs if s < oldest]:
                    del self._inputs[old]
                self._prune_at = max(self._PRUNE_AT, 2 * len(self._inputs))
            return None
        for old in [s for s in self._inputs if s <= stamp_ns]:
            del self._inputs[old]
        if self._taken is not None and stamp_ns <= self._taken:
            self.duplicates += 1
            return None
        self._taken = stamp_ns
        (lq, lqd), (fq, fqd) = inputs['leader_state'], inputs['follower_state']
        self.estimator.add(Sample(stamp_ns, lq, lqd, fq, fqd, inputs['leader_wrench'],
                                  inputs['follower_wrench']))
        if self._next is not None and stamp_ns < self._next:
            return None                             # not due
        self._next = (stamp_ns // self.period_ns + 1) * self.period_ns
        ready = self.estimator.estimate()
        self._returned = ready.samples
        return ready

    def close(self) -> list[Estimate]:
        """Return the estimate of every sample if new (else none): the inputs ended.

        New: samples came after the last estimate returned (or none was), else that one
        stands; estimating again would project again from a different guess, the same
        point but not the same bits. The node publishes these at its shutdown and
        scripts/estimate_from_bag.py appends them at the bag's end.
        """
        if self._returned == self.estimator.samples:
            return []
        ready = self.estimator.estimate()
        self._returned = ready.samples
        return [ready]
