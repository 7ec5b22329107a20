"""What each piece of the cell's own transport infrastructure buys, against plain rclpy.

Each piece has a switch that puts the plain rclpy path back. For each piece, the graph
runs (scripts/run_cell.py, the paper scenario, Strategy 2, --no-record) of the figures it
was made for are made with it and without it, taking turns in one run of the benchmark so
that both see the same machine; each figure is the median over repeats, and its gain the
ratio that is better when above 1 (a rate or real-time factor over its plain value, a
late fraction or a period over its piece's value). A piece is worth keeping when one of
its figures gains at least KEEP_GAIN.

The pieces (:data:`PIECES`):
  cdr              messages to and from CDR bytes in Python at every DDS endpoint
                   (transport/cdr.py; off: DUALARM_CDR=rclpy)
  intra_process    the composed cell's messages between its nodes by reference, not over
                   DDS (transport/intra_process.py; off: DUALARM_INTRA_PROCESS=off)

The slot-filling message builders and the spread estimate were measured so too, did not
pay, and were removed (docs/performance.md).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from dualarm_sim.benchmarks.baseline_checkout import Checkout
from dualarm_sim.benchmarks.graph_benchmarks import lockstep_figures, realtime_figures, run_cell

KEEP_GAIN = 1.2      # a piece pays when one figure a user sees gains this much


@dataclass(frozen=True)
class Figure:
    """One figure of a run: its name, the run's options, what it reads, which way is better."""

    name: str
    options: tuple[str, ...]
    key: str                  # in lockstep_figures / realtime_figures
    higher_is_better: bool


@dataclass(frozen=True)
class Piece:
    """A piece of infrastructure, its figures, and the environment that turns it off."""

    name: str
    figures: tuple[Figure, ...]
    off_env: dict[str, str]


LOCKSTEP_PROCESSES = ('lockstep_processes_rtf', (), 'rtf', True)
LOCKSTEP_COMPOSED = ('lockstep_composed_rtf', ('--composed',), 'rtf', True)
REALTIME_PROCESSES_500HZ = [
    ('realtime_processes_500hz_rate_hz', ('--realtime', '--rate', '500'), 'rate_hz', True),
    ('realtime_processes_500hz_late_fraction', ('--realtime', '--rate', '500'),
     'late_fraction', False)]
REALTIME_COMPOSED = [
    ('realtime_composed_1khz_late_fraction', ('--realtime', '--composed'), 'late_fraction',
     False),
    ('realtime_composed_1khz_period_p99_ms', ('--realtime', '--composed'), 'period_p99_ms',
     False),
    ('realtime_composed_1khz_period_max_ms', ('--realtime', '--composed'), 'period_max_ms',
     False)]


def _figures(*specs) -> tuple[Figure, ...]:
    return tuple(Figure(name, tuple(options), key, better)
                 for name, options, key, better in specs)


PIECES = (
    Piece('cdr', _figures(LOCKSTEP_PROCESSES, *REALTIME_PROCESSES_500HZ),
          off_env={'DUALARM_CDR': 'rclpy'}),
    Piece('intra_process', _figures(LOCKSTEP_COMPOSED, *REALTIME_COMPOSED),
          off_env={'DUALARM_INTRA_PROCESS': 'off'}),
)


def gain(on: float | None, off: float | None, higher_is_better: bool) -> float | None:
    """Return how much better ``on`` is than ``off`` as a ratio (> 1: the piece helps)."""
    if on is None or off is None:
        return None
    better, worse = (on, off) if higher_is_better else (off, on)
    if worse == 0.0:
        return math.inf if better > 0.0 else 1.0
    return better / worse


def piece_figures(piece: Piece, duration: float, repeats: int, env: dict[str, str],
                  checkout: Checkout) -> dict:
    """Return each figure of ``piece`` with it and without it, their gain, and the verdict.

    The runs of one set of options serve every figure read from them; with and without
    take turns, ``repeats`` times.
    """
    off_env = {**env, **piece.off_env}
    reports: dict[tuple[str, ...], dict[str, list[dict]]] = {}
    for options in dict.fromkeys(figure.options for figure in piece.figures):
        base = ['--duration', str(duration), *options]
        kept = reports[options] = {'on': [], 'off': []}
        for _ in range(repeats):
            kept['on'].append(run_cell(base, env, checkout))
            kept['off'].append(run_cell(base, off_env, checkout))
    result: dict = {'figures': {}}
    for figure in piece.figures:
        read = realtime_figures if '--realtime' in figure.options else lockstep_figures
        on = read(reports[figure.options]['on'])[figure.key]
        off = read(reports[figure.options]['off'])[figure.key]
        result['figures'][figure.name] = {'with': on, 'without': off,
                                          'gain': gain(on, off, figure.higher_is_better)}
    gains = [f['gain'] for f in result['figures'].values() if f['gain'] is not None]
    result['best_gain'] = max(gains) if gains else None
    result['pays'] = bool(gains) and max(gains) >= KEEP_GAIN
    return result


def infrastructure_figures(duration: float, repeats: int, env: dict[str, str],
                           checkout: Checkout, only: tuple[str, ...] = ()) -> dict:
    """Return :func:`piece_figures` of every piece (or of those named in ``only``)."""
    return {piece.name: piece_figures(piece, duration, repeats, env, checkout)
            for piece in PIECES if not only or piece.name in only}


def markdown_table(figures: dict) -> str:
    """Return the figures as the markdown table of docs/performance.md."""
    lines = ['| piece | figure | with | without | gain | pays (>= 1.2x) |',
             '|---|---|---|---|---|---|']
    for name, piece in figures.items():
        for i, (figure, values) in enumerate(piece['figures'].items()):
            cells = [_number(values['with']), _number(values['without']),
                     _number(values['gain'], 'x')]
            verdict = ('yes' if piece['pays'] else 'no') if i == 0 else ''
            lines.append(f'| {name if i == 0 else ""} | {figure} | ' + ' | '.join(cells)
                         + f' | {verdict} |')
    return '\n'.join(lines) + '\n'


def _number(value: float | None, unit: str = '') -> str:
    if value is None:
        return '-'
    if math.isinf(value):
        return 'inf'
    return f'{value:.3g}{unit}'
