#!/usr/bin/env python3
"""How fast the load is identified: the old excitation against the designed Fourier path.

    python scripts/bench_identification.py [--seeds 3] [--duration 1.5]
                                           [--json docs/identification.json]

The estimation scenario (scenarios/estimation.yaml: sensor noise sigma 0.05 N, 0.002 N m,
offsets, the estimator estimating them) in the twin, lockstep (dualarm_sim.identification),
for each load of dualarm_sim.identification.LOADS (the scenario's 4 kg bar and two that
nothing is tuned for), each excitation (the scenario's faded sines; trajectory fourier, the
package's stored design) and each noise seed, all in one run. Printed and written: the
errors of mass, CoM and inertia at 0.5 s and 1 s, when each target (mass 0.5 %, CoM 2 mm,
inertia 5 %) is first met and from when it stays met, and what the design model predicts
of each path (log det of the information on L, condition number, torque and velocity
ratios, the distance to the joint limits, the RMS errors sensor noise alone would leave).
"""

import argparse
import json
from pathlib import Path

from dualarm_sim import identification
from dualarm_sim.benchmarks.identification_benchmark import (
    EXCITATIONS,
    TIMES,
    design_figures,
    identification_run,
    worst_over_seeds,
)
from dualarm_sim.bringup.starter.install_paths import scenario_path
from dualarm_sim.closed_loop import scenario_values
from dualarm_sim.comparison import replace_between

BEGIN, END = '<!-- identification: begin', '<!-- identification: end -->'


def main() -> None:
    """Run every (load, excitation, seed), print a table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--duration', type=float, default=1.5, help='each run [s]')
    parser.add_argument('--publish-period', type=float, default=0.01, help='[s]')
    parser.add_argument('--json', type=Path, default=Path('docs/identification.json'))
    parser.add_argument('--markdown', type=Path, default=None,
                        help="rewrite the table between this file's identification markers")
    args = parser.parse_args()
    runs, design = [], {}
    for load in identification.LOADS:
        for name, parameters in EXCITATIONS.items():
            design[f'{load.name}/{name}'] = design_figures(name, parameters, load)
            for seed in range(args.seeds):
                run = identification_run(load, name, parameters, seed, args.duration,
                                         args.publish_period)
                runs.append(run)
                print(_line(run), flush=True)
    summary = worst_over_seeds(runs)
    print('\nworst over seeds (mass %, CoM mm, inertia %):')
    for key, row in summary.items():
        print(f'{key:<34}' + '  '.join(
            f'{time}: {100 * row[time]["mass_rel"]:.3f} {row[time]["com_mm"]:.2f} '
            f'{100 * row[time]["inertia_rel"]:.2f}' for time in ('at_0.5s', 'at_1s'))
            + f'  all met from {row["all_stays_s"]}')
    result = {
        'what': 'estimation scenario in the twin (lockstep), errors of the published '
                'estimate; mass_rel and inertia_rel [1] (inertia: relative Frobenius norm '
                'about the CoM), com_mm [mm]; met: first_s / stays_s (to the run end) [s]',
        'targets': identification.TARGETS,
        'duration_s': args.duration, 'publish_period_s': args.publish_period,
        'seeds': args.seeds,
        'noise_sigma': scenario_values(scenario_path(identification.SCENARIO))[
            'plant_simulator']['leader_sensor_noise_sigma'],
        'loads': [vars(load) for load in identification.LOADS],
        'excitations': EXCITATIONS,
        'design_model': design,
        'worst_over_seeds': summary,
        'runs': runs,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + '\n')
    print(f'written: {args.json}')
    if args.markdown is not None:
        args.markdown.write_text(replace_between(
            args.markdown.read_text(), BEGIN, END, identification.table(summary)))
        print(f'written: {args.markdown}')


def _line(run: dict) -> str:
    cells = [f'{run["load"]:<16} {run["excitation"]:<11} seed {run["seed"]}']
    for time in TIMES:
        errors = run[f'at_{time:g}s']
        cells.append(f'{time:g} s: m {100 * errors["mass_rel"]:.3f} % c '
                     f'{errors["com_mm"]:.2f} mm I {100 * errors["inertia_rel"]:.2f} %')
    cells.append(f'all met from {run["met"]["all"]["stays_s"]}')
    cells.append(f'leader ratio {run["cell"]["leader_torque_over_limit_max"]:.2f}, '
                 f'{run["cell"]["verdict"]["verdict"]}')
    return ' | '.join(cells)


if __name__ == '__main__':
    main()
