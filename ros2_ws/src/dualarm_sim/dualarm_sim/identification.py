"""How fast each excitation identifies the load: the estimation scenario in the twin.

One run per (load, excitation, seed) of :func:`dualarm_sim.closed_loop.run_scenario` on
``scenarios/estimation.yaml`` (lockstep: the graph's run to the bit) with the plant's load,
grasps and noise seed and the leader's trajectory replaced, and the estimator publishing
every ``publish_period`` (publishing does not change the estimate: the estimator reads R
without folding). Per run: the errors of mass, centre of mass and inertia (those of
:func:`~dualarm_control.estimation.estimate.estimate_errors`) of the estimate published at
each time, the figures at chosen times, and when each target is first met and from when
it stays met (to the run's end). ``scripts/bench_identification.py`` runs them all and
writes docs/identification.json.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from dualarm_control.config import resolve
from dualarm_control.estimation.estimate import estimate_errors
from dualarm_sim.bringup.starter.install_paths import scenario_path
from dualarm_sim.closed_loop import run_scenario, scenario_values
from dualarm_sim.plant import true_load_parameters
from dualarm_sim.simulator_parameters import SIMULATOR_PARAMETERS, simulator_settings

SCENARIO = 'estimation'
TARGETS = {'mass_rel': 0.005, 'com_mm': 2.0, 'inertia_rel': 0.05}   # issue 19, item 6


@dataclass(frozen=True)
class Load:
    """A load to identify: mass, inertia and where its centre of mass sits.

    Mass [kg], inertia about its CoM in load axes [kg m^2], the CoM from the middle of the
    two grasps, load axes [m].
    """

    name: str
    mass: float
    inertia: tuple[tuple[float, ...], ...]
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    note: str = ''


def _box(mass: float, size: Sequence[float], yaw: float = 0.0) -> tuple[tuple[float, ...], ...]:
    """Return a solid box's inertia about its CoM [kg m^2], turned by ``yaw`` about z."""
    x, y, z = size
    principal = np.diag([y * y + z * z, x * x + z * z, x * x + y * y]) * mass / 12.0
    rotation = pin.utils.rotate('z', yaw)
    return tuple(map(tuple, rotation @ principal @ rotation.T))


# The scenario's bar, and two loads no test or design tunes for.
LOADS = (
    Load('bar_4kg', 4.0, ((0.01, 0.0, 0.0), (0.0, 0.085, 0.0), (0.0, 0.0, 0.085)),
         note='scenarios/estimation.yaml: the 4 kg bar, CoM midway between the grasps'),
    Load('long_bar_1.5kg', 1.5, _box(1.5, (1.2, 0.03, 0.03)),
         note='a light 1.2 m bar (3 cm square), CoM midway'),
    Load('box_5kg_offset', 5.0, _box(5.0, (0.2, 0.12, 0.1), yaw=0.35), (0.04, 0.03, -0.05),
         note='a heavy compact box (0.2 x 0.12 x 0.1 m, turned 20 deg about z) hung '
              "off-centre: CoM 4, 3, -5 cm from the grasps' middle"),
)


def scenario_for(load: Load, trajectory: dict[str, Any], seed: int, duration: float,
                 publish_period: float,
                 physics: str = 'pinocchio') -> dict[str, dict[str, Any]]:
    """Return estimation.yaml's sections with the load, the path, the seed and the physics."""
    values = scenario_values(scenario_path(SCENARIO))
    plant = values['plant_simulator']
    defaults = resolve(SIMULATOR_PARAMETERS, {})
    offset = np.asarray(load.com_offset, dtype=float)
    plant.update({
        'duration': float(duration), 'seed': int(seed), 'load_mass': float(load.mass),
        'physics': physics,
        'load_inertia': np.asarray(load.inertia, dtype=float).ravel().tolist()})
    for role in ('leader', 'follower'):
        xyz = np.asarray(plant.get(f'{role}_grasp_xyz', defaults[f'{role}_grasp_xyz']),
                         dtype=float)
        plant[f'{role}_grasp_xyz'] = (xyz - offset).tolist()
    values['leader_position_controller'].update(trajectory)
    values['load_estimator']['publish_period'] = float(publish_period)
    return values


@dataclass(frozen=True)
class History:
    """The errors of each estimate a run published, by publication time."""

    time: np.ndarray                         # [s]
    errors: dict[str, np.ndarray]            # TARGETS' keys: mass_rel [1], com_mm, inertia_rel
    condition: np.ndarray                    # the estimator's condition number [1]
    cell: dict[str, Any]                     # what the run asked of the cell (RUN_FIGURES)


RUN_FIGURES = ('leader_torque_over_limit_max', 'follower_torque_over_limit_max',
               'leader_position_error_max_m', 'protective_stop', 'verdict')


def run(load: Load, trajectory: dict[str, Any], seed: int, duration: float = 1.0,
        publish_period: float = 0.01, physics: str = 'pinocchio') -> History:
    """Run the estimation scenario with ``load`` and the leader parameters ``trajectory``.

    ``physics``: the plant's, ``pinocchio`` or ``mujoco`` (the estimator on MuJoCo's
    sensors).
    """
    values = scenario_for(load, trajectory, seed, duration, publish_period, physics)
    records = []
    summary = run_scenario(values, on_step=lambda record: records.append(record)
                           if record.estimate is not None else None)
    truth = true_load_parameters(simulator_settings(values['plant_simulator']).plant)[:3]
    times, rows, condition = [], [], []
    for record in records:
        estimate = record.estimate
        times.append(record.time)
        condition.append(estimate.condition_number)
        if estimate.mass > 0 and np.all(np.isfinite(estimate.inertia)):
            errors = estimate_errors(estimate.mass, estimate.com, estimate.inertia, *truth)
        else:
            errors = dict.fromkeys(TARGETS, np.inf)
        rows.append([errors[key] for key in TARGETS])
    table = np.array(rows, dtype=float).reshape(-1, len(TARGETS))
    return History(np.array(times), {key: table[:, i] for i, key in enumerate(TARGETS)},
                   np.array(condition), {key: summary[key] for key in RUN_FIGURES})


def at(history: History, time: float) -> dict[str, float]:
    """Return the errors of the newest estimate published by ``time`` [s] (inf: none)."""
    index = np.searchsorted(history.time, time + 1e-9, side='right') - 1
    if index < 0:
        return dict.fromkeys(TARGETS, float('inf'))
    return {key: float(history.errors[key][index]) for key in TARGETS}


def met_times(history: History) -> dict[str, dict[str, float | None]]:
    """Return, per target, when it is first met and from when it stays met (None: never).

    'stays' is to the run's end; a target met by every estimate after some time t is met
    from t on.
    """
    result: dict[str, dict[str, float | None]] = {}
    for key, limit in list(TARGETS.items()) + [('all', None)]:
        if key == 'all':
            met = np.all([history.errors[k] <= v for k, v in TARGETS.items()], axis=0)
        else:
            met = history.errors[key] <= limit
        first = float(history.time[np.argmax(met)]) if np.any(met) else None
        stays = None
        if met.size and met[-1]:
            failing = np.flatnonzero(~met)
            stays = float(history.time[failing[-1] + 1] if failing.size else history.time[0])
        result[key] = {'first_s': first, 'stays_s': stays}
    return result


def table(summary: dict[str, dict[str, Any]]) -> str:
    """Return the markdown table of ``worst_over_seeds`` (see bench_identification.py)."""
    lines = ['| load | excitation | 0.5 s: mass, CoM, inertia | 1 s: mass, CoM, inertia '
             '| all targets met from | torque ratio leader, follower | eps max |',
             '|---|---|---|---|---|---|---|']
    for key, row in summary.items():
        load, excitation = key.split('/')
        cells = []
        for time in ('at_0.5s', 'at_1s'):
            errors = row[time]
            marks = {name: '' if errors[name] <= limit else ' (x)'
                     for name, limit in TARGETS.items()}
            cells.append(f'{100 * errors["mass_rel"]:.3f} %{marks["mass_rel"]}, '
                         f'{errors["com_mm"]:.2f} mm{marks["com_mm"]}, '
                         f'{100 * errors["inertia_rel"]:.1f} %{marks["inertia_rel"]}')
        stays = row['all_stays_s']
        cells.append('not by the end' if stays is None else f'{stays:.2f} s')
        cells.append(f'{row["leader_torque_ratio"]:.2f}, {row["follower_torque_ratio"]:.2f}')
        cells.append(f'{1e3 * row["eps_max_m"]:.2f} mm')
        lines.append(f'| {load} | {excitation} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'
