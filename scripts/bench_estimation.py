#!/usr/bin/env python3
"""Accuracy of the load estimator on the simulated cell, with real wrist-sensor noise.

    python scripts/bench_estimation.py [--mass 8] [--duration 10] [--json out/estimation.json]
                                       [--spikes 0.01] [--outlier-gate inf]

The default cell (two PUMA 560s, a bar held at two points 0.5 m apart, gravity on) runs the
default excitation trajectory in one Python loop (dualarm_sim.closed_loop: plant, leader
and follower laws, no ROS) with sensor noise sigma 0.05 N and 0.002 N m per axis at 1 kHz;
every state goes to the estimator as the node would give it. With --spikes, that fraction
of the readings (from sample 100 on) gets a 200 N spike on one force axis of one sensor
(drawn with --seed). Printed and written: the errors of mass, centre of mass and inertia
(relative Frobenius norm of I_c) against the simulator's truth, the mass error over its
reported standard deviation, the covariance inflation for serial correlation, the samples
skipped as outliers or saturated, the time until the mass stays within 1 %, the condition
number, and the estimator's cost per sample (wall and thread CPU time: the CPU time does
not count waiting for a busy machine's cores). Targets (issue 5): mass <= 0.5 %,
CoM <= 2 mm, inertia <= 5 %.
"""

import argparse
import json
from pathlib import Path

from dualarm_control.estimation.estimator_settings import EstimatorSettings
from dualarm_sim.benchmarks.estimation_accuracy import accuracy_figures


def main() -> None:
    """Run the excitation, estimate, compare with the truth, print and write the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--mass', type=float, default=8.0, help='load mass [kg]')
    parser.add_argument('--duration', type=float, default=10.0, help='excitation [s]')
    parser.add_argument('--seed', type=int, default=0, help='sensor noise seed')
    parser.add_argument('--json', type=Path, default=Path('out/estimation.json'))
    parser.add_argument('--spikes', type=float, default=0.0,
                        help='fraction of readings with a 200 N spike [1]')
    parser.add_argument('--outlier-gate', type=float, default=EstimatorSettings().outlier_gate,
                        help='chi-square gate of the estimator; inf: off [1]')
    args = parser.parse_args()

    figures = accuracy_figures(args.mass, args.duration, args.seed, args.spikes,
                               args.outlier_gate)
    for name, value in figures.items():
        shown = f'{value:.6g}' if isinstance(value, float) else str(value)
        print(f'{name:<30} {shown}')
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(figures, indent=2) + '\n')
    print(f'written: {args.json}')


if __name__ == '__main__':
    main()
