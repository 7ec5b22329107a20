"""The estimator's inputs and outputs over time: samples by stamp, estimates on schedule."""

from __future__ import annotations

from collections import deque

from dualarm_control.estimation.estimate import Estimate, Sample
from dualarm_control.estimation.online_estimator import LoadEstimator
from dualarm_control.estimation.pieces import run_pieces


class EstimationStream:
    """Samples from four streams of inputs, and when to publish: the same live and offline.

    Inputs come one at a time as (stamp, name, value) with the names of :attr:`INPUTS`; once
    the four of a stamp are in they make one :class:`Sample`. A stamp not newer than the
    last sample taken is a duplicate (an unstarted plant resends state 0) and is skipped.
    An estimate is due at the first sample and at every multiple of ``period_ns`` of data
    time after it. The node and scripts/estimate_from_bag.py both run this, so a bag
    replayed offline gives the live node's estimates.

    With ``spread``, an estimate's work is spread over the sample it is due at and the ones
    after it, a piece a sample (:meth:`LoadEstimator.estimate_pieces`: least squares, their
    serial correlation, each Newton step of the projection if one is needed, the status),
    so that no one sample of a 1 kHz loop carries all of it, and it is returned at the
    sample after its last piece (the node's message and publication): three samples late
    without a projection, 7-9 with one from the previous projection, about 70
    with the first (the barrier method). Its first piece runs at the sample it is due at
    (it reads the samples); then each sample runs as many pieces as estimates are in
    flight, the oldest's first. It is the estimate of the samples up to the one it was due
    at, whatever came after, the same to the bit; one that needs no more work (too few
    samples) is returned at once; estimates come out in the order they fell due;
    :meth:`flush` finishes those in flight (the inputs stopped).
    """

    INPUTS = ('leader_state', 'follower_state', 'leader_wrench', 'follower_wrench')

    def __init__(self, estimator: LoadEstimator, period_ns: int, spread: bool = False) -> None:
        """Wrap ``estimator``; publish every ``period_ns`` of data time [ns]."""
        if period_ns <= 0:
            raise ValueError(f'the publish period must be > 0 ns, got {period_ns}')
        self.estimator = estimator
        self.period_ns = int(period_ns)
        self.spread = bool(spread)
        self.duplicates = 0
        self.reset()

    def reset(self) -> None:
        """Forget the inputs, the samples and the publish schedule."""
        self.estimator.reset()
        self._inputs: dict[int, dict[str, object]] = {}
        self._taken: int | None = None
        self._next: int | None = None
        # due, not finished: [its pieces, its estimate once they ran], oldest first
        self._pieces: deque[list] = deque()
        self._finished: deque[Estimate] = deque()      # finished, not returned yet
        self._returned: int | None = None               # samples of the last one returned

    def offer(self, stamp_ns: int, name: str, value) -> Estimate | None:
        """Take one input; return the estimate when one is due, else None.

        ``value``: (q, qd) for a state, the (6,) reading for a wrench.
        """
        inputs = self._inputs.setdefault(stamp_ns, {})
        inputs[name] = value
        if len(inputs) < len(self.INPUTS):
            if len(self._inputs) > 100:              # stamps that never complete
                for old in sorted(self._inputs)[:-50]:
                    del self._inputs[old]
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
        due = self._next is None or stamp_ns >= self._next
        if due:
            self._next = (stamp_ns // self.period_ns + 1) * self.period_ns
        if not self.spread:
            if not due:
                return None
            ready = self.estimator.estimate()
            self._returned = ready.samples
            return ready
        ready = self._finished.popleft() if self._finished else None
        # as many pieces as estimates in flight, the oldest first: projections run in the
        # order the estimates fell due (each starts from the one before), and estimates
        # due every sample cannot pile up
        budget = len(self._pieces)
        for entry in self._pieces:
            while budget and entry[1] is None:
                self._advance(entry)
                budget -= 1
        if due:
            entry = [self.estimator.estimate_pieces(), None]
            self._pieces.append(entry)
            self._advance(entry)                     # its first piece: the samples so far
        self._retire()
        if ready is None and self._finished and not self._pieces and due:
            ready = self._finished.popleft()         # nothing more to it (too few samples)
        if ready is not None:
            self._returned = ready.samples
        return ready

    @staticmethod
    def _advance(entry: list) -> None:
        """Run the next piece of an estimate in flight; keep its estimate when done."""
        if entry[1] is None:
            try:
                next(entry[0])
            except StopIteration as done:
                entry[1] = done.value

    def _retire(self) -> None:
        """Move the finished estimates at the head of the ones in flight to the finished."""
        while self._pieces and self._pieces[0][1] is not None:
            self._finished.append(self._pieces.popleft()[1])

    @property
    def in_flight(self) -> bool:
        """Whether an estimate is due but not returned yet (``spread``)."""
        return bool(self._pieces) or bool(self._finished)

    def flush(self) -> list[Estimate]:
        """Return the estimates in flight, finished, oldest first (none in flight after)."""
        for entry in self._pieces:
            if entry[1] is None:
                entry[1] = run_pieces(entry[0])
        self._retire()
        ready = list(self._finished)
        self._finished.clear()
        if ready:
            self._returned = ready[-1].samples
        return ready

    def close(self) -> list[Estimate]:
        """Return :meth:`flush`, then the estimate of every sample if new: the inputs ended.

        New: samples came after the last estimate returned (or none was), else that one
        stands; estimating again would project again from a different guess, the same
        point but not the same bits. The node publishes these at its shutdown and
        scripts/estimate_from_bag.py appends them at the bag's end.
        """
        ready = self.flush()
        if self._returned != self.estimator.samples:
            ready.append(self.estimator.estimate())
            self._returned = ready[-1].samples
        return ready
