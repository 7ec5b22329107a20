"""The run's report: report.json, with the verdict, the realtime figures and the estimate."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dualarm_control.exchange import to_nanoseconds
from dualarm_control.starter.monitor import Monitor, message_stamp, topic_series
from dualarm_control.verdict import DELTA_TOLERANCE, run_verdict


def write_report(options, scenario, monitor, steps, period, sim_wall, wall, exits, failure,
                 recorded, interrupted, usage, scheduled) -> dict:
    """Return the run's report, also written to report.json in ``options.report``."""
    tracking = topic_series(monitor, '/leader/tracking', steps)
    status = topic_series(monitor, '/compensation/status', steps)
    plant = monitor.plant_status()
    stop = plant.get('protective_stop')
    if stop:          # the figures are the cell's up to its protective stop
        end = int(stop['step']) * to_nanoseconds(period)
        tracking = [m for m in tracking if message_stamp(m) < end]
        status = [m for m in status if message_stamp(m) < end]
    ratio = max((float(np.max(np.abs(m.torque_required) / m.torque_limit))
                 for m in tracking), default=float('nan'))
    eps_max = max((m.position_error_norm for m in tracking), default=float('nan'))
    delta = tracking[0].position_error_bound if tracking else float('nan')
    counters = plant.get('counters', {})
    verdict = run_verdict(
        eps_max, delta, ratio,
        {role: int(counters.get(f'{role}_at_limit', 0)) for role in ('leader', 'follower')},
        stop, failure or (None if tracking else 'no step was answered'),
        period * sum(m.position_error_norm > delta * (1.0 + DELTA_TOLERANCE)
                     for m in tracking))
    report = {
        'scenario': str(scenario),
        'strategy': options.strategy,
        'clock_mode': 'realtime' if options.realtime else 'lockstep',
        'namespace': options.namespace,
        'ok': failure is None,
        'failure': failure,
        # within_bounds | degraded | protective_stop | failed, and what it rests on
        # (dualarm_control/verdict.py); run_cell.py exits with its code
        'verdict': verdict,
        'interrupted': interrupted,          # the stop signal's name, or None
        'control_period_s': period,
        'steps': len(tracking),
        'sim_time_s': len(tracking) * period,
        'wall_time_s': wall,
        'real_time_factor': len(tracking) * period / sim_wall if sim_wall > 0 else 0.0,
        'leader_torque_over_limit_max': ratio,
        'leader_steps_at_torque_limit': sum(any(m.joint_at_torque_limit) for m in tracking),
        'leader_position_error_max_m': eps_max,
        'delta_m': delta,
        'compensation_active_s': sum(m.compensation_active for m in status) * period,
        **estimate_report(monitor),
        'messages_received': dict(monitor.counts),
        'bag': str(options.bag) if options.bag is not None else None,
        'messages_recorded': recorded,
        # of the run's steps 0 .. steps-1, how many each topic delivered (all: nothing lost)
        'steps_received': {t: sum(1 for s in m if s < steps * to_nanoseconds(period))
                           for t, m in monitor.messages.items()},
        'exit_codes': exits,
        # each process's peak resident memory (VmHWM) [MB], proportional set size (shared
        # pages divided among their processes) [MB] and CPU time [s] (start-up included),
        # read just before it was stopped: per node, or 'composed' for the one process of
        # a composed run (the monitor with every node)
        'node_rss_mb': {name: u['rss_mb'] for name, u in usage.items() if u},
        'node_pss_mb': {name: u['pss_mb'] for name, u in usage.items() if u},
        'node_cpu_s': {name: u['cpu_s'] for name, u in usage.items() if u},
        # the plant's last word: its counters (rejected, stale, late, missed commands per
        # arm) and its wall-clock step period
        'plant_status': monitor.plant_status() or None,
        # realtime: what each process ran with (nodes/scheduling.py: 'rr 20', 'nice 10')
        'scheduling': scheduled,
        'realtime': (realtime_report(monitor.plant_status(), period) if options.realtime
                     else None),
        # every node's parameters as it ran with them (defaults, files, -p, the starter's)
        'parameters': _described_parameters(options.report),
    }
    options.report.mkdir(parents=True, exist_ok=True)
    (options.report / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
    return report


def _described_parameters(folder: Path) -> dict | None:
    """Return every node's parameters from the run's run_parameters.json (None: none)."""
    path = folder / 'run_parameters.json'
    return json.loads(path.read_text())['run']['parameters'] if path.is_file() else None


def realtime_report(status: dict, control_period: float) -> dict | None:
    """Return what a realtime run achieved, from the plant's /sim/status (None without one).

    ``late``: steps that used a command not answering the state before them (an older one
    again, or none came in time); ``missing``: steps without a command within
    command_timeout (the drives held). Fractions are of the steps taken.
    """
    if not status:
        return None
    steps, wall = int(status['step']), float(status['wall_time_s'])
    counters, period = status['counters'], status['step_period_s']
    roles = ('leader', 'follower')
    late = {role: int(counters[f'{role}_late']) for role in roles}
    missing = {role: int(counters[f'{role}_missed']) for role in roles}
    return {
        'finished': bool(status['finished']),
        'steps': steps,
        'wall_time_s': wall,
        'target_rate_hz': 1.0 / control_period,
        'achieved_rate_hz': steps / wall if wall > 0 else 0.0,
        'real_time_factor': steps * control_period / wall if wall > 0 else 0.0,
        # count, mean, std, min, max, p50, p99 of the wall period, and p50, p99 of |T - dt|
        'step_period_s': period,
        'period_jitter_s': period['std'],
        'late': late,
        'missing': missing,
        'late_fraction': {r: late[r] / steps if steps else None for r in roles},
        'missing_fraction': {r: missing[r] / steps if steps else None for r in roles},
        'rejected': {role: int(counters[f'{role}_rejected']) for role in roles},
    }


def _reported_status() -> dict[int, str]:
    from dualarm_control.estimation.estimate_status import STATUS_NAMES

    return {**STATUS_NAMES, 5: 'ground_truth'}     # LoadEstimate.STATUS_GROUND_TRUTH


REPORTED_STATUS = _reported_status()


def estimate_report(monitor: Monitor) -> dict:
    """Return the final estimate (the node's last word), the truth, and the errors."""
    from dualarm_control.estimation.estimate import estimate_errors
    from dualarm_control.nodes.conversions import message_to_estimate_fields

    estimate = message_to_estimate_fields(monitor.estimates[-1]) if monitor.estimates else None
    truth = message_to_estimate_fields(monitor.truth[-1]) if monitor.truth else None
    for fields in (estimate, truth):             # the status by name: converged, ...
        if fields is not None:
            fields['status'] = REPORTED_STATUS.get(fields['status'], str(fields['status']))
    errors = None
    if estimate is not None and truth is not None and estimate['mass_kg'] > 0:
        errors = estimate_errors(estimate['mass_kg'], estimate['com_m'],
                                 estimate['inertia_kgm2'], truth['mass_kg'], truth['com_m'],
                                 truth['inertia_kgm2'])
    return {'load_estimate': estimate, 'load_truth': truth, 'load_estimate_error': errors}
