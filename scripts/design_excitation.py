#!/usr/bin/env python3
"""Design the Fourier excitation of the default cell and store it as the package's data.

    python scripts/design_excitation.py [--out ros2_ws/src/dualarm_control/config/...]
                                        [--starts 4] [--iterations 150] [--seed 0]

The default cell (two PUMA 560s, the bar's grasps 0.5 m apart, the estimation scenario's
sensor noise) and its 4 kg bar as the design load (torques only): the coefficients that
maximise the information on L over the first 0.5 s and 1 s within both arms' limits
(dualarm_control.excitation). Prints each start's objective; writes the design.
"""

import argparse
from pathlib import Path

import numpy as np

from dualarm_control.excitation.design_cell import design_cell
from dualarm_control.excitation.design_file import save_design
from dualarm_control.excitation.optimiser import DesignSettings, optimise
from dualarm_control.trajectory import PAPER_Q_I_DEG
from dualarm_sim.plant import PlantConfig

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / 'ros2_ws/src/dualarm_control/config/fourier_excitation.yaml'
NOISE = (0.05, 0.05, 0.05, 0.002, 0.002, 0.002)      # [N, N m], scenarios/estimation.yaml
DESIGN_LOAD_MASS = 4.0                                 # [kg], scenarios/estimation.yaml
DESIGN_LOAD_INERTIA = ((0.01, 0, 0), (0, 0.085, 0), (0, 0, 0.085))   # [kg m^2]


def main() -> None:
    """Optimise, print, write."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=OUT)
    parser.add_argument('--starts', type=int, default=DesignSettings().starts)
    parser.add_argument('--iterations', type=int, default=DesignSettings().iterations)
    parser.add_argument('--seed', type=int, default=DesignSettings().seed)
    args = parser.parse_args()
    settings = DesignSettings(starts=args.starts, iterations=args.iterations, seed=args.seed)
    cell = design_cell(PlantConfig(), NOISE, NOISE, DESIGN_LOAD_MASS, DESIGN_LOAD_INERTIA)
    design, parts = optimise(cell, np.deg2rad(PAPER_Q_I_DEG), settings, log=print)
    print('best:', parts)
    save_design(design, args.out, comment=(
        'The Fourier excitation of the default cell (PUMA 560 pair, scenarios/estimation.yaml'
        "'s\nsensor noise, its 4 kg bar as the design load), made by "
        f'scripts/design_excitation.py\n--starts {args.starts} --iterations {args.iterations} '
        f'--seed {args.seed}: q_j(t) = q0_j + sum_k sine_jk sin(2 pi k f t)\n'
        '+ cosine_jk cos(2 pi k f t), f = base_frequency [Hz], coefficients [rad].'))
    print(f'written: {args.out}')


if __name__ == '__main__':
    main()
