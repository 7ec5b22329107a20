"""The wall-clock timing of a realtime graph, as the twin replays it (no ROS).

A realtime cell is its laws plus *when* each message arrives. The plant simulator measures
that at its own end, where it matters (its ``/sim/status`` ``timing``): the wall time
between two of its steps, and for each state k when the answers to it came in, counted
from the moment state k was published:

- ``leader``: the leader's effort command for state k;
- ``follower``: the follower's effort command for state k;
- ``supervisor``: the supervisor's compensating wrench of step k, counted from the leader's
  answer to state k (its trigger: the leader's tracking of k); measured with the plant's
  ``timing_probe``;

and how many states got no answer at all (``lost``). :func:`fit` turns that into a
:class:`TimingModel` (each latency an empirical distribution: 101 quantiles), which
:meth:`TimingModel.schedule` samples, independently per step, into the times the twin's
realtime run uses (``dualarm_sim/closed_loop.py``). :meth:`TimingModel.scaled` multiplies
every latency (the margin: how much slower a graph may answer before the laws fail),
:meth:`TimingModel.zero` is lockstep (every answer at once, every period exact).

A node reads its other inputs (the supervisor's output of the step before) at its answer's
arrival less ``compute``, the fastest answer it ever gave (the 1st percentile of its
latency: its own work and the hops, without any wait); it answers only the newest state it
has: a state is dropped unanswered when the next one was published before the node read
it, or when its answer would arrive after the next state's.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
import json
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

QUANTILES = 101
NODES = ('leader', 'follower', 'supervisor')
MODELS = Path(__file__).resolve().parent / 'timing_models'   # fitted on this project's machines
Array = NDArray[np.float64]


@dataclass(frozen=True)
class Distribution:
    """An empirical distribution: its values at probabilities 0, 0.01, ..., 1 [s]."""

    quantiles: tuple[float, ...] = (0.0, 0.0)

    @classmethod
    def of(cls, samples) -> Distribution:
        """Return the distribution of ``samples`` (finite values; zero if there are none)."""
        values = np.asarray(samples, dtype=float)
        values = values[np.isfinite(values)]
        if not len(values):
            return cls()
        return cls(tuple(np.quantile(values, np.linspace(0.0, 1.0, QUANTILES)).tolist()))

    def sample(self, rng: np.random.Generator, size: int) -> Array:
        """Return ``size`` independent draws (inverse transform, linear between quantiles)."""
        q = np.asarray(self.quantiles)
        return np.interp(rng.random(size), np.linspace(0.0, 1.0, len(q)), q)

    def percentile(self, p: float) -> float:
        """Return the value at ``p`` percent."""
        q = np.asarray(self.quantiles)
        return float(np.interp(p / 100.0, np.linspace(0.0, 1.0, len(q)), q))

    def scaled(self, factor: float) -> Distribution:
        """Return the distribution of ``factor`` times a draw."""
        return Distribution(tuple(factor * v for v in self.quantiles))


@dataclass(frozen=True)
class Schedule:
    """The wall times [s] of one realtime run, per state k (sampled from a model).

    ``published[k]``: state k goes out; ``answer[n][k]``: node n's answer to state k
    arrives (inf: lost); ``read[n][k]``: when node n took its other inputs for it.
    The supervisor's are counted from the leader's answer, which triggers it.
    """

    published: Array
    answer: dict[str, Array]
    read: dict[str, Array]


@dataclass(frozen=True)
class TimingModel:
    """Latencies, jitter and losses of a realtime graph (see the module doc)."""

    control_period: float
    tick_period: Distribution
    leader: Distribution
    follower: Distribution
    supervisor: Distribution
    lost: dict[str, float] = field(default_factory=lambda: dict.fromkeys(NODES, 0.0))
    source: str = ''

    @classmethod
    def zero(cls, control_period: float) -> TimingModel:
        """Return lockstep's timing: exact periods, every answer at once, none lost."""
        period = Distribution((control_period, control_period))
        return cls(control_period, period, Distribution(), Distribution(), Distribution(),
                   source='lockstep')

    def latency(self, node: str) -> Distribution:
        """Return node ``node``'s latency distribution."""
        return getattr(self, node)

    def compute(self, node: str) -> float:
        """Return how long before its answer arrives a node read its inputs [s]."""
        return self.latency(node).percentile(1.0)

    def scaled(self, factor: float) -> TimingModel:
        """Return the model with every latency ``factor`` times as long (jitter kept)."""
        return replace(self, leader=self.leader.scaled(factor),
                       follower=self.follower.scaled(factor),
                       supervisor=self.supervisor.scaled(factor),
                       source=f'{self.source} x{factor:g}')

    def schedule(self, steps: int, seed: int = 0) -> Schedule:
        """Return the times of ``steps`` states, drawn independently per step."""
        rng = np.random.default_rng(seed)
        periods = self.tick_period.sample(rng, steps)
        published = np.concatenate([[0.0], np.cumsum(periods[:-1])])
        answer, read = {}, {}
        for node in NODES:
            latency = self.latency(node).sample(rng, steps)
            lost = rng.random(steps) < self.lost.get(node, 0.0)
            latency[lost] = np.inf
            compute = min(self.compute(node), float(np.min(latency)) if steps else 0.0)
            answer[node] = latency            # from the trigger; made absolute below
            read[node] = latency - compute
        for node in ('leader', 'follower'):
            answer[node] = published + answer[node]
            read[node] = published + read[node]
        answer['supervisor'] = answer['leader'] + answer['supervisor']
        read['supervisor'] = answer['leader'] + read['supervisor']
        return Schedule(published, answer, read)

    def summary(self) -> dict[str, float]:
        """Return p50 / p99 of every latency and the tick period [s], and the losses."""
        out = {'control_period': self.control_period}
        for name in ('tick_period',) + NODES:
            distribution = getattr(self, name)
            out[f'{name}_p50'] = distribution.percentile(50)
            out[f'{name}_p99'] = distribution.percentile(99)
        out.update({f'{node}_lost': self.lost.get(node, 0.0) for node in NODES})
        return out

    def to_json(self) -> str:
        """Return the model as JSON (what :meth:`from_json` reads)."""
        return json.dumps(asdict(self), indent=1)

    @classmethod
    def from_json(cls, text: str) -> TimingModel:
        """Return a model written by :meth:`to_json`."""
        data = json.loads(text)
        for name in ('tick_period',) + NODES:
            data[name] = Distribution(tuple(data[name]['quantiles']))
        return cls(**data)

    @classmethod
    def load(cls, path: str | Path) -> TimingModel:
        """Read a model from a JSON file."""
        return cls.from_json(Path(path).read_text(encoding='utf-8'))


def fit(statuses: list[dict], source: str = '') -> TimingModel:
    """Return the model of realtime runs from their plants' final ``/sim/status``.

    Each ``status['timing']`` holds what a plant measured (:class:`TimingRecord`); several
    runs (of one control period) make one model, each quantile the mean of theirs and each
    loss the mean of theirs.
    """
    timings = [status.get('timing') for status in statuses]
    if not timings or not all(timings):
        raise ValueError('a plant status has no timing: a realtime run measures it')
    periods = {float(status['control_period']) for status in statuses}
    if len(periods) != 1:
        raise ValueError(f'the runs have different control periods: {sorted(periods)}')

    def mean(name: str) -> Distribution:
        return Distribution(tuple(np.mean([t[name] for t in timings], axis=0).tolist()))

    lost = {node: float(np.mean([t['lost_fraction'][node] for t in timings]))
            for node in NODES}
    return TimingModel(periods.pop(), mean('tick_period'), mean('leader'), mean('follower'),
                       mean('supervisor'), lost, source)


class TimingRecord:
    """What a realtime plant measures of its graph's timing, for :func:`fit`.

    Per state k (preallocated for ``capacity`` states; later ones are not kept): when it
    was published, when each arm's first command for it came, and with the probe when the
    leader's tracking of k (the supervisor's trigger) and the supervisor's compensating
    wrench of step k came. Wall times in seconds from any fixed origin.
    """

    def __init__(self, capacity: int) -> None:
        """Keep up to ``capacity`` states."""
        self.capacity = int(capacity)
        self._times = {name: np.full(self.capacity, np.nan)
                       for name in ('published', 'leader', 'follower', 'tracking',
                                    'supervisor')}
        self.count = 0                     # states published

    def note(self, name: str, k: int, now: float) -> None:
        """Note that ``name`` ('published', an arm, 'tracking', 'supervisor') of state k came."""
        if 0 <= k < self.capacity:
            times = self._times[name]
            if np.isnan(times[k]):
                times[k] = now
            if name == 'published':
                self.count = max(self.count, k + 1)

    def status(self, tick_periods: Array) -> dict:
        """Return the quantiles :func:`fit` reads, and how many states went unanswered.

        The last state published is left out (its answers may be on their way).
        """
        n = min(self.count, self.capacity) - 1
        t = {name: times[:max(n, 0)] for name, times in self._times.items()}
        published = t['published']
        answered = np.isfinite(published)
        latency = {'leader': t['leader'] - published, 'follower': t['follower'] - published,
                   'supervisor': t['supervisor'] - t['tracking']}
        lost = {'leader': t['leader'], 'follower': t['follower'], 'supervisor': t['supervisor']}
        probe = bool(np.isfinite(t['tracking']).any())
        out = {'tick_period': list(Distribution.of(tick_periods).quantiles),
               'states': int(answered.sum()), 'probe': probe}
        for node in NODES:
            out[node] = list(Distribution.of(latency[node][answered]).quantiles)
        out['lost_fraction'] = {
            node: (float(np.mean(~np.isfinite(lost[node][answered])))
                   if answered.any() and (node != 'supervisor' or probe) else 0.0)
            for node in NODES}
        return out


def fitted_model(name: str = 'processes_250hz') -> TimingModel:
    """Return a timing model shipped with the package (``timing_models/<name>.json``).

    ``processes_250hz``: five processes in real time at their default rate;
    ``composed_1khz``: every node in one process at 1 kHz (scripts/fit_timing.py wrote
    them from runs of scripts/run_cell.py --realtime; each says its source).
    """
    path = MODELS / f'{name}.json'
    if not path.is_file():
        known = sorted(p.stem for p in MODELS.glob('*.json'))
        raise FileNotFoundError(f'no timing model {name!r}; known: {known}')
    return TimingModel.load(path)
