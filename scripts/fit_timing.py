#!/usr/bin/env python3
"""Fit the twin's timing model to a realtime run: what the plant measured of its graph.

    python scripts/fit_timing.py out/run/report.json [-o MODEL.json]

Reads the run's report.json (scripts/run_cell.py --realtime: the plant's /sim/status with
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
    parser.add_argument('report', type=Path, help="a realtime run's report.json")
    parser.add_argument('-o', '--output', type=Path, default=None, help='write the model here')
    args = parser.parse_args()
    try:
        report = json.loads(args.report.read_text())
        status = report.get('plant_status') or {}
        source = (f"{report.get('scenario', '?')}, {report.get('strategy', '?')}, "
                  f"{'composed' if 'composed' in report.get('node_cpu_s', {}) else 'processes'}"
                  f", {status.get('control_period', 0) * 1e3:g} ms, {args.report}")
        model = fit(status, source)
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
