#!/usr/bin/env python3
"""Write (or check) the key tables of ros2_ws/src/dualarm_control/scenarios/README.md.

    python scripts/scenario_keys.py            # rewrite the tables from the specs
    python scripts/scenario_keys.py --check    # exit 1 if the README's tables are stale

The tables list every parameter each node declares (its ParameterSpecs: default,
description with the unit, accepted range), between the README's ``keys: begin`` and
``keys: end`` markers, so that the documented keys cannot drift from the code.
"""

import argparse
from pathlib import Path
import sys

from dualarm_sim.scenario_check import node_parameters

README = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src' / 'dualarm_control' / \
    'scenarios' / 'README.md'
BEGIN, END = '<!-- keys: begin', '<!-- keys: end -->'
NODES = tuple(node_parameters().items())        # the nodes' specs: one map


def value_text(value) -> str:
    """Return a default as the README shows it."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f'{value + 0.0:.6g}'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(value_text(v) for v in value) + ']'
    return str(value)


def tables() -> str:
    """Return the markdown tables of every node's keys."""
    lines = []
    for node, specs in NODES:
        lines += [f'### `{node}`', '', '| key | default | what [unit] | accepts |',
                  '|---|---|---|---|']
        for spec in specs:
            accepts = []
            if spec.choices:
                accepts.append(' / '.join(f'`{c}`' for c in spec.choices))
            if spec.low is not None or spec.high is not None:
                accepts.append(f'{value_text(spec.low)} .. {value_text(spec.high)}')
            if spec.lengths:
                accepts.append(f'{" or ".join(map(str, spec.lengths))} values')
            if not spec.read_only:
                accepts.append('settable at run time')
            description = spec.description.replace('|', '\\|')
            lines.append(f'| `{spec.name}` | `{value_text(spec.default)}` | {description} | '
                         f'{"; ".join(accepts)} |')
        lines.append('')
    return '\n'.join(lines)


def main() -> int:
    """Rewrite or check the README; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true', help='only check, exit 1 if stale')
    args = parser.parse_args()
    text = README.read_text(encoding='utf-8')
    start = text.index('\n', text.index(BEGIN)) + 1
    stop = text.index(END)
    updated = text[:start] + tables() + text[stop:]
    if args.check:
        if updated != text:
            print(f'{README}: the key tables are stale; run scripts/scenario_keys.py',
                  file=sys.stderr)
            return 1
        return 0
    README.write_text(updated, encoding='utf-8')
    print(f'written: {README}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
