#!/usr/bin/env python3
"""Print the project's speed figures and write them as JSON.

    python scripts/bench.py [--quick] [--json out/bench.json]

Each figure is the median of repeats, measured in this one run (compare ratios, not
absolute numbers, across machines). Figures so far:
  plant_steps_per_s   core plant steps per second at a 1 ms step (8 kg load, gravity,
                      holding torques, sensor noise on): target >= 20,000 (20x real time)
"""

import argparse
import json
from pathlib import Path
import statistics
import time

from dualarm_sim.plant import DualArmPlant, PlantConfig
from dualarm_sim.sensors import SensorSpec


def bench_plant(steps: int, repeats: int) -> float:
    """Return the median plant steps per second over ``repeats`` runs of ``steps``."""
    spec = SensorSpec(noise_sigma=(0.5,) * 3 + (0.05,) * 3, cutoff_hz=200.0)
    plant = DualArmPlant(PlantConfig(dt=1e-3, leader_sensor=spec, follower_sensor=spec))
    rates = []
    for _ in range(repeats):
        plant.reset()
        hold = plant.holding_torques()
        leader, follower = hold['leader'] + 0.5, hold['follower']
        start = time.perf_counter()
        for _ in range(steps):
            plant.step(leader, follower)
        rates.append(steps / (time.perf_counter() - start))
    return statistics.median(rates)


def main() -> None:
    """Run the benchmarks, print the table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer repeats (under a minute)')
    parser.add_argument('--json', type=Path, default=Path('out/bench.json'),
                        help='where to write the figures (default: out/bench.json)')
    args = parser.parse_args()
    steps, repeats = (2000, 3) if args.quick else (10_000, 7)
    figures = {'plant_steps_per_s': bench_plant(steps, repeats)}
    figures['plant_real_time_factor_at_1ms'] = figures['plant_steps_per_s'] * 1e-3
    print(f'{"figure":<34}{"value":>14}')
    for name, value in figures.items():
        print(f'{name:<34}{value:>14,.1f}')
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(figures, indent=2) + '\n')
    print(f'written: {args.json}')


if __name__ == '__main__':
    main()
