"""Every scenario under every strategy, in the twin: the figures the strategies compare by.

One row per (scenario, strategy) of :func:`dualarm_sim.closed_loop.run_scenario` in lockstep
(the graph's run to the bit): the leader's largest torque over its limits and its steps at
a limit, eps (Eq. 24) at most and in delta, the time past delta, the follower's largest
torque ratio, the final estimate's errors (and its mass error in its own reported standard
deviations, with its status: what a user trusts it by), the verdict; and the same run in
real time: the twin under the five-process graph's measured timing at 250 Hz
(:func:`dualarm_sim.timing.fitted_model`, seed 0), its torque ratio, eps and verdict.
``scripts/compare_strategies.py`` writes them to docs/strategies.json, the tables of
docs/strategies.md and the README, and one figure per scenario with the strategies
overlaid. ``physics`` runs the same rows on the MuJoCo plant (docs/physics.md):
docs/strategies_mujoco.json and its table, and :func:`differences` says where the two
physics' figures part by more than DIFFERENCE.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from dualarm_control.supervisor import STRATEGIES
from dualarm_sim.closed_loop import run_scenario, scenario_values
from dualarm_sim.timing import fitted_model

SCENARIOS = ('paper_section4', 'light_load', 'lift_and_carry', 'heavy_gravity', 'ur5_pair',
             'estimation')
REALTIME_MODEL = 'processes_250hz'   # the realtime columns' timing model
DIFFERENCE = 0.10     # a figure of MuJoCo's that parts from pinocchio's by more is listed
# the markers of the differences' table in a markdown file (docs/physics.md)
DIFFERENCES = ('<!-- physics differences: begin', '<!-- physics differences: end -->')


@dataclass(frozen=True)
class Row:
    """One scenario under one strategy (units in the names)."""

    scenario: str
    strategy: str
    leader_ratio_max: float
    leader_steps_at_limit: int
    follower_ratio_max: float
    follower_steps_at_limit: int
    eps_max_m: float
    eps_max_delta: float
    time_past_delta_s: float
    load_known_at_s: float | None
    estimate_mass_rel: float | None
    estimate_com_mm: float | None
    estimate_inertia_rel: float | None
    estimate_mass_error_in_std: float | None
    estimate_status: str | None
    verdict: str
    protective_stop: str | None
    realtime_leader_ratio_max: float
    realtime_eps_max_delta: float
    realtime_verdict: str
    physics: str = 'pinocchio'

    def as_dict(self) -> dict[str, Any]:
        """Return the row as JSON-ready data."""
        return asdict(self)


@dataclass(frozen=True)
class Series:
    """What a figure draws of one run: time [s], eps [m], the leader's torque ratio [1]."""

    time: np.ndarray
    eps: np.ndarray
    leader_ratio: np.ndarray


def _values(path, physics: str) -> dict[str, dict[str, Any]]:
    values = scenario_values(path)
    values['plant_simulator'] = {**values['plant_simulator'], 'physics': physics}
    return values


def compare(scenario: str, strategy: str, path,
            physics: str = 'pinocchio') -> tuple[Row, Series]:
    """Run ``scenario`` (its file at ``path``) under ``strategy``; return its row and series.

    ``physics``: the plant's (``plant_simulator.physics``), over the scenario's.
    """
    records = []
    summary = run_scenario(_values(path, physics), strategy=strategy,
                           on_step=records.append)
    verdict = summary['verdict']
    errors = summary['load_estimate_error'] or {}
    stop = summary['protective_stop']
    model = fitted_model(REALTIME_MODEL)
    realtime = run_scenario(_values(path, physics), strategy=strategy,
                            control_period=model.control_period, timing=model, seed=0)
    row = Row(
        scenario=scenario, strategy=strategy,
        leader_ratio_max=summary['leader_torque_over_limit_max'],
        leader_steps_at_limit=summary['steps_at_limit']['leader'],
        follower_ratio_max=summary['follower_torque_over_limit_max'],
        follower_steps_at_limit=summary['steps_at_limit']['follower'],
        eps_max_m=summary['leader_position_error_max_m'],
        eps_max_delta=verdict['eps_max_in_delta'],
        time_past_delta_s=summary['steps_past_bound'] * summary['control_period'],
        load_known_at_s=summary['load_known_at_s'],
        estimate_mass_rel=errors.get('mass_rel'), estimate_com_mm=errors.get('com_mm'),
        estimate_inertia_rel=errors.get('inertia_rel'),
        estimate_mass_error_in_std=errors.get('mass_error_in_std'),
        estimate_status=errors.get('status'),
        verdict=verdict['verdict'], protective_stop=None if stop is None else stop['reason'],
        realtime_leader_ratio_max=realtime['leader_torque_over_limit_max'],
        realtime_eps_max_delta=realtime['verdict']['eps_max_in_delta'],
        realtime_verdict=realtime['verdict']['verdict'], physics=physics)
    series = Series(np.array([r.time for r in records]),
                    np.array([r.position_error for r in records]),
                    np.array([r.leader_ratio for r in records]))
    return row, series


def table(rows: list[Row]) -> str:
    """Return the markdown table of ``rows``."""
    lines = ['| scenario | strategy | leader torque / limit, max | leader steps at a limit | '
             'eps max (delta) | time past delta | follower torque / limit | '
             'estimate: mass; CoM; inertia | mass error / its std; status | verdict | '
             'realtime 250 Hz (twin): torque / limit; eps (delta); verdict |',
             '|---|---|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        estimate = ('-' if r.estimate_mass_rel is None else
                    f'{r.estimate_mass_rel * 100:.2f} %; {r.estimate_com_mm:.2f} mm; '
                    f'{r.estimate_inertia_rel * 100:.1f} %')
        trust = ('-' if r.estimate_mass_error_in_std is None else
                 f'{r.estimate_mass_error_in_std:.1f}; {r.estimate_status}')
        verdict = r.verdict.replace('_', ' ')
        lines.append(
            f'| {r.scenario} | {r.strategy} | {r.leader_ratio_max:.3f} | '
            f'{r.leader_steps_at_limit} | {r.eps_max_m * 1e3:.3f} mm '
            f'({r.eps_max_delta:.1f}) | {r.time_past_delta_s:.3f} s | '
            f'{r.follower_ratio_max:.3f} | {estimate} | {trust} | {verdict} | '
            f'{r.realtime_leader_ratio_max:.3f}; {r.realtime_eps_max_delta:.1f}; '
            f"{r.realtime_verdict.replace('_', ' ')} |")
    return '\n'.join(lines) + '\n'


COMPARED = (('leader_ratio_max', 'leader torque / limit'), ('eps_max_m', 'eps max'),
            ('follower_ratio_max', 'follower torque / limit'),
            ('estimate_mass_rel', 'estimate mass error'),
            ('estimate_com_mm', 'estimate CoM error'),
            ('estimate_inertia_rel', 'estimate inertia error'),
            ('realtime_leader_ratio_max', 'realtime torque / limit'),
            ('realtime_eps_max_delta', 'realtime eps'))
# below these the figures are at their noise floor: a relative difference says nothing
FLOORS = {'estimate_mass_rel': 1e-3, 'estimate_com_mm': 0.5, 'estimate_inertia_rel': 0.01,
          'eps_max_m': 1e-6}


def differences(rows: list[Row], others: list[Row]) -> list[tuple[str, str, str, float,
                                                                   float]]:
    """Return (scenario, strategy, figure, pinocchio's, MuJoCo's) where they part.

    Figures of the same scenario and strategy whose relative difference is over DIFFERENCE
    (each above its noise floor, FLOORS), and a verdict that differs (as 0 / 1).
    """
    found = []
    ours = {(r.scenario, r.strategy): r for r in rows}
    for other in others:
        row = ours.get((other.scenario, other.strategy))
        if row is None:
            continue
        for name, label in COMPARED:
            a, b = getattr(row, name), getattr(other, name)
            if a is None or b is None:
                continue
            floor = FLOORS.get(name, 0.0)
            if max(abs(a), abs(b)) > floor and abs(b - a) > DIFFERENCE * max(abs(a), floor):
                found.append((row.scenario, row.strategy, label, a, b))
        for name in ('verdict', 'realtime_verdict'):
            if getattr(row, name) != getattr(other, name):
                found.append((row.scenario, row.strategy, name.replace('_', ' '),
                              getattr(row, name), getattr(other, name)))
    return found


def difference_table(found: list[tuple]) -> str:
    """Return the markdown table of :func:`differences`."""
    lines = ['| scenario | strategy | figure | pinocchio | MuJoCo |', '|---|---|---|---|---|']
    for scenario, strategy, label, a, b in found:
        shown = [f'{x:.4g}' if isinstance(x, float) else str(x).replace('_', ' ')
                 for x in (a, b)]
        lines.append(f'| {scenario} | {strategy} | {label} | {shown[0]} | {shown[1]} |')
    return '\n'.join(lines) + '\n'


def markers(physics: str = 'pinocchio') -> tuple[str, str]:
    """Return the begin and end markers of ``physics``' table in a markdown file."""
    name = 'strategies' if physics == 'pinocchio' else f'strategies on {physics}'
    return f'<!-- {name}: begin', f'<!-- {name}: end -->'


def replace_between(text: str, begin: str, end: str, body: str) -> str:
    """Return ``text`` with what lies between the marker lines ``begin`` and ``end`` replaced.

    :raises ValueError: when a marker is missing.
    """
    start, stop = text.find(begin), text.find(end)
    if start < 0 or stop < start:
        raise ValueError(f'markers {begin!r} ... {end!r} not found')
    head = text[:text.index('\n', start) + 1]
    return head + body + text[stop:]


__all__ = ['DIFFERENCE', 'DIFFERENCES', 'SCENARIOS', 'STRATEGIES', 'Row', 'Series', 'compare',
           'difference_table', 'differences', 'markers', 'replace_between', 'table']
