"""The identification benchmark: each load under each excitation, and what the design predicts.

The estimation scenario in the twin (:mod:`dualarm_sim.identification`) for each load of
``identification.LOADS`` and each excitation of :data:`EXCITATIONS`, one run per noise seed
(:func:`identification_run`); the worst over seeds (:func:`worst_over_seeds`); and what the
design model says of each path (:func:`design_figures`). scripts/bench_identification.py
prints and writes them.
"""

import numpy as np

from dualarm_control.config import resolve
from dualarm_control.excitation.design_cell import design_cell
from dualarm_control.excitation.information import (
    condition_number,
    log_det,
    parameter_information,
    predicted_errors,
)
from dualarm_control.position_control import LEADER_PARAMETERS
from dualarm_control.trajectory import trajectory_from_parameters
from dualarm_sim import identification
from dualarm_sim.simulator_parameters import simulator_settings

EXCITATIONS = {
    'excitation': {},                                            # the scenario's own
    'fourier': {'trajectory': 'fourier', 'fourier_duration': 10.0},
}
TIMES = (0.5, 1.0)                                               # [s]


def design_figures(name: str, parameters: dict, load) -> dict:
    """Return what the design model says of an excitation with ``load``'s torques."""
    values = identification.scenario_for(load, parameters, 0, 1.0, 0.1)
    plant = simulator_settings(values['plant_simulator']).plant
    leader = resolve(LEADER_PARAMETERS, values['leader_position_controller'])
    trajectory = trajectory_from_parameters(leader)
    noise = values['plant_simulator']['leader_sensor_noise_sigma']
    cell = design_cell(plant, noise, values['plant_simulator']['follower_sensor_noise_sigma'],
                       load.mass, load.inertia)
    figures = {}
    for time in TIMES:
        information = cell.information(trajectory, time, step=2)
        figures[f'log_det_L_{time:g}s'] = log_det(parameter_information(information))
        figures[f'condition_{time:g}s'] = condition_number(information)
        figures[f'noise_only_rms_{time:g}s'] = predicted_errors(information,
                                                                cell.load_parameters)
    path = cell.figures(trajectory, np.arange(0.0, 10.0, 0.002))
    figures.update({key: float(value) for key, value in vars(path).items()})
    return figures


def identification_run(load: identification.Load, name: str, parameters: dict, seed: int,
                       duration: float, publish_period: float) -> dict:
    """Return one run's record: the errors at TIMES, when the targets are met, the cell's."""
    history = identification.run(load, parameters, seed, duration, publish_period)
    return {'load': load.name, 'excitation': name, 'seed': seed,
            **{f'at_{time:g}s': identification.at(history, time) for time in TIMES},
            'met': identification.met_times(history), 'cell': history.cell}


def worst_over_seeds(runs: list[dict]) -> dict:
    """Return, per (load, excitation), the worst over seeds: errors, stays, the cell's."""
    summary = {}
    for run in runs:
        key = f'{run["load"]}/{run["excitation"]}'
        row = summary.setdefault(key, {f'at_{t:g}s': dict.fromkeys(
            identification.TARGETS, 0.0) for t in TIMES} | {
                'all_stays_s': 0.0, 'leader_torque_ratio': 0.0, 'follower_torque_ratio': 0.0,
                'eps_max_m': 0.0})
        for time in TIMES:
            for name, value in run[f'at_{time:g}s'].items():
                row[f'at_{time:g}s'][name] = max(row[f'at_{time:g}s'][name], value)
        for name, figure in (('leader_torque_ratio', 'leader_torque_over_limit_max'),
                             ('follower_torque_ratio', 'follower_torque_over_limit_max'),
                             ('eps_max_m', 'leader_position_error_max_m')):
            row[name] = max(row[name], run['cell'][figure])
        stays = run['met']['all']['stays_s']
        row['all_stays_s'] = (None if stays is None or row['all_stays_s'] is None
                              else max(row['all_stays_s'], stays))
    return summary
