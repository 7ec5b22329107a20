#!/usr/bin/env python3
"""Fit the twin's timing model to realtime runs: what the plant measured of its graph.

    python scripts/fit_timing.py RUN/report.json [RUN2/report.json ...] [-o MODEL.json]

Reads each run's report.json (scripts/run_cell.py --realtime: the plant's /sim/status with
its ``timing``), prints the model's figures and writes it (dualarm_sim.timing), e.g. to
ros2_ws/src/dualarm_sim/dualarm_sim/timing_models/processes_250hz.json, the model the
twin's realtime tests and scripts/realtime_margin.py use.
"""

import argparse
import json
from pathlib import Path
import sys

from dualarm_sim.timing import fit


def main() -> int:
    """Fit, print, write."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('reports', type=Path, nargs='+', help="realtime runs' report.json")
    parser.add_argument('-o', '--output', type=Path, default=None, help='write the model here')
    args = parser.parse_args()
    try:
        reports = [json.loads(path.read_text()) for path in args.reports]
        first = reports[0]
        kind = 'composed' if 'composed' in first.get('node_cpu_s', {}) else 'five processes'
        scenarios = sorted({f"{Path(r.get('scenario', '?')).stem} ({r.get('strategy', '?')})"
                            for r in reports})
        source = (f"{len(reports)} run(s) of {', '.join(scenarios)}, {kind}, "
                  f"{first.get('control_period_s', 0) * 1e3:g} ms")
        model = fit([report.get('plant_status') or {} for report in reports], source)
    except (OSError, ValueError, KeyError) as error:
        print(f'fit_timing: {error}', file=sys.stderr)
        return 1
    for name, value in model.summary().items():
        unit = '' if name.endswith('lost') else ' ms'
        print(f'  {name:<24} {value * (1 if unit == "" else 1e3):.4g}{unit}')
    if args.output is not None:
        args.output.write_text(model.to_json() + '\n')
        print(f'  written: {args.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
