#!/usr/bin/env python3
"""Measure what each piece of the cell's transport infrastructure buys over plain rclpy.

    python scripts/bench_infrastructure.py [--duration S] [--repeats N] [--only cdr,...]
                                           [--json docs/infrastructure.json]
                                           [--markdown docs/performance.md]

Each piece's figures with it and without it, taking turns in this one run (the pieces and
their switches: dualarm_sim/benchmarks/infrastructure_benchmark.py). --markdown rewrites
the table between the file's ``infrastructure: begin`` and ``infrastructure: end`` markers.
"""

import argparse
import json
import os
from pathlib import Path
import sys

from dualarm_sim.benchmarks.baseline_checkout import Checkout
from dualarm_sim.benchmarks.infrastructure_benchmark import (
    PIECES,
    infrastructure_figures,
    markdown_table,
)
from dualarm_sim.comparison import replace_between

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = '<!-- infrastructure: begin', '<!-- infrastructure: end -->'


def main() -> int:
    """Run the benchmark, print its table, write what was asked; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=2.0, help='each run [s simulated]')
    parser.add_argument('--repeats', type=int, default=3, help='runs with and without')
    parser.add_argument('--only', default='', help='comma-separated pieces (default: all)')
    parser.add_argument('--json', type=Path, help='write the figures here')
    parser.add_argument('--markdown', type=Path, help="rewrite this file's table")
    args = parser.parse_args()
    only = tuple(name for name in args.only.split(',') if name)
    unknown = set(only) - {piece.name for piece in PIECES}
    if unknown:
        parser.error(f'unknown pieces: {sorted(unknown)}; known: '
                     f'{[piece.name for piece in PIECES]}')
    figures = infrastructure_figures(args.duration, args.repeats, dict(os.environ),
                                     Checkout(ROOT), only)
    figures = {'duration_s': args.duration, 'repeats': args.repeats, 'pieces': figures}
    table = markdown_table(figures['pieces'])
    print(table, end='')
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2) + '\n')
    if args.markdown:
        text = args.markdown.read_text(encoding='utf-8')
        args.markdown.write_text(replace_between(text, BEGIN, END, table), encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
