"""A run's progress on stderr: a bar on a terminal, else a line now and then."""

from __future__ import annotations

import sys
import time

PROGRESS_LINE_PERIOD = 2.0    # [s] wall time between two progress lines when not a terminal


class ProgressLines:
    """Progress on a pipe or a file: a line every PROGRESS_LINE_PERIOD with rate and ETA."""

    def __init__(self) -> None:
        """Print the first line PROGRESS_LINE_PERIOD from now."""
        self.next = time.monotonic() + PROGRESS_LINE_PERIOD

    def __call__(self, sim: float, duration: float, wall: float, final: bool = False) -> None:
        """Print a line if one is due (or ``final``): ``sim`` of ``duration`` s in ``wall`` s."""
        now = time.monotonic()
        if now < self.next and not final:
            return
        self.next = now + PROGRESS_LINE_PERIOD
        rate = sim / wall if wall > 0 else 0.0
        eta = (duration - sim) / rate if rate > 0 else float('nan')
        print(f'run_cell: {sim:.3f} / {duration:g} s simulated in {wall:.1f} s wall '
              f'(x{rate:.2f} real time), ETA {eta:.0f} s', file=sys.stderr, flush=True)


def progress_bar(sim: float, duration: float, wall: float) -> None:
    """Redraw the terminal's progress bar: ``sim`` of ``duration`` s in ``wall`` s."""
    width = 30
    done = min(sim / duration, 1.0) if duration > 0 else 1.0
    bar = '#' * int(done * width) + '-' * (width - int(done * width))
    rate = sim / wall if wall > 0 else 0.0
    sys.stderr.write(f'\r[{bar}] {sim:6.3f} / {duration:g} s sim   x{rate:5.2f} real time')
    sys.stderr.flush()
