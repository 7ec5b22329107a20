"""The run's report: report.json, with the verdict, the realtime figures and the estimate."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dualarm_control.exchange import to_nanoseconds
from dualarm_control.verdict import DELTA_TOLERANCE, run_verdict
from dualarm_sim.bringup.starter.monitor import Monitor, message_stamp, topic_series


def write_report(options, scenario, monitor, steps, period, sim_wall, wall, exits, failure,
                 recorded, interrupted, usage, scheduled, cpu=None, plan=None) -> dict:
    """Return the run's report, also written to report.json in ``options.report``.

    Its figures are those of every step the monitor kept (what it heard, and what the bag
    holds that it did not: Monitor.take_from_bag); ``record`` says whether that is every
    step the leader answered (:func:`run_record`), and the verdict is never within bounds
    when it is not.
    """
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
    record = run_record(monitor, tracking, period, stop)
    realtime = realtime_report(plant, period) if options.realtime else None
    # a stop signal is not the software's failure: the run's figures hold up to it
    stopped = (f'stopped by {interrupted} after {len(tracking)} steps'
               if interrupted and failure == f'interrupted by {interrupted}'
               else None)
    verdict = run_verdict(
        eps_max, delta, ratio,
        {role: int(counters.get(f'{role}_at_limit', 0)) for role in ('leader', 'follower')},
        stop, None if stopped else failure or (None if tracking else 'no step was answered'),
        period * sum(m.position_error_norm > delta * (1.0 + DELTA_TOLERANCE)
                     for m in tracking), record=record, timing=realtime, interrupted=stopped)
    report = {
        'scenario': str(scenario),
        'strategy': options.strategy,
        'clock_mode': 'realtime' if options.realtime else 'lockstep',
        'physics': plant.get('physics'),      # the plant's, from its /sim/status
        'namespace': options.namespace,
        'ok': failure is None,
        'failure': failure,
        # within_bounds | degraded | protective_stop | failed | interrupted, and what it
        # rests on
        # (dualarm_control/verdict.py); run_cell.py exits with its code
        'verdict': verdict,
        'interrupted': interrupted,          # the stop signal's name, or None
        'control_period_s': period,
        'steps': len(tracking),
        # the steps the figures cover, the leader answered and the plant took (run_record)
        'record': record,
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
        # realtime: what each process ran with (transport/scheduling.py: 'rr 20', 'nice 10')
        'scheduling': scheduled,
        'realtime': realtime,
        # what a step cost: each process's CPU per step while the plant stepped, the total
        # against the twin's (its laws alone) and the machine's load (bringup/starter/step_cost.py)
        'cpu': cpu,
        # the rate check before the start: the twin's step here, the load it predicted
        'rate_plan': None if plan is None else {
            'requested_period_s': plan.requested_period, 'period_s': plan.period,
            'twin_step_cpu_ms': plan.twin_step_cpu * 1e3,
            'predicted_load': plan.predicted_load, 'cores': plan.cores,
            'busy_elsewhere': plan.busy_elsewhere,
            'message': plan.message},
        # every node's parameters as it ran with them (defaults, files, -p, the starter's)
        'parameters': _described_parameters(options.report),
    }
    options.report.mkdir(parents=True, exist_ok=True)
    (options.report / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
    return report


def run_record(monitor: Monitor, tracking: list, period: float, stop) -> dict[str, int]:
    """Return how many steps the report covers, the leader answered and the plant took.

    A step k is the plant's from state k to k + 1 with the leader's answer to state k; the
    answer to the newest state, which no step applied, is not counted.

    ``ticked``: the plant's steps, by its final /sim/status or by the newest state kept
    (the bag's when the starter was stopped before the plant: its status then is the
    start's), up to a protective stop. ``answered``: at least the steps the plant found the
    leader's command on time for (ticked less its late and missed ones), and every step
    kept; a step the leader never answered (realtime: it took a newer state) is one the
    plant counted late, not one the record lacks.
    """
    status = monitor.plant_status()
    states = monitor.messages['/leader/joint_states']
    ticked = max(int(status.get('step', 0)),
                 round(max(states) / to_nanoseconds(period)) if states else 0)
    if stop:
        ticked = min(ticked, int(stop['step']))
    counters = status.get('counters', {}) if status.get('finished') else {}
    on_time = ticked - int(counters.get('leader_late', 0)) - int(counters.get('leader_missed', 0))
    end = ticked * to_nanoseconds(period)
    covered = sum(1 for m in tracking if message_stamp(m) < end)
    return {'steps': covered, 'answered': max(covered, on_time), 'ticked': ticked}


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
        # late and missing together: the steps that did not apply the answer to their state
        'missed_fraction': {r: (late[r] + missing[r]) / steps if steps else None
                            for r in roles},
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
