"""A run's verdict: did the cell keep its bounds, and if not, by how much and for how long.

- ``within_bounds``: the leader's error eps stayed within delta, with a stated tolerance
  (``DELTA_TOLERANCE``: Strategy 2 acts once eps has passed delta, so it overshoots a
  little by design), and no drive was asked for its torque limit;
- ``degraded``: the run went to its end but left those bounds (eps max in delta, the
  leader's largest torque ratio, the time past the bound, the steps at a limit per arm),
  or its figures do not stand for the whole run: its record is incomplete (the report
  holds fewer of the leader's steps than the leader answered), or in real time it missed
  its rate by more than RATE_TOLERANCE or more than LATE_LIMIT of an arm's commands came
  late (its ``timing`` reasons, kept apart from the control's in ``timing_reasons``);
- ``protective_stop``: the plant (a driver) stopped the arms (its reason and time);
- ``failed``: the software failed (a node died, a timeout): the figures are not the cell's;
- ``interrupted``: a stop signal (Ctrl-C, a kill) ended the run before its end: its
  figures are the cell's up to then, and the reasons say what they showed so far.

scripts/run_cell.py exits with :data:`EXIT_CODES` of the verdict (130, as a shell gives a
process SIGINT ended, when interrupted).
The starter and the twin (dualarm_sim/closed_loop.py) give their runs the same verdict.
"""

from __future__ import annotations

from collections.abc import Mapping

VERDICTS = ('within_bounds', 'degraded', 'protective_stop', 'failed', 'interrupted')
EXIT_CODES = {'within_bounds': 0, 'failed': 1, 'degraded': 3, 'protective_stop': 4,
              'interrupted': 130}
DELTA_TOLERANCE = 0.1      # eps may pass delta by this fraction and still be within bounds
RATE_TOLERANCE = 0.02      # a realtime run keeps its rate at >= 98 % of the target
LATE_LIMIT = 0.05          # ... and at most 5 % of each arm's commands late (or missing)


def run_verdict(eps_max: float, delta: float, torque_ratio_max: float,
                steps_at_limit: Mapping[str, int], protective_stop: Mapping | None = None,
                failure: str | None = None, time_past_bound: float = 0.0,
                record: Mapping[str, int] | None = None,
                timing: Mapping | None = None, interrupted: str | None = None) -> dict:
    """Return the verdict of a run and what it rests on.

    :param eps_max: the leader's largest error [m]; :param delta: its bound [m];
    :param torque_ratio_max: the leader's largest required torque over its limit [1];
    :param steps_at_limit: per arm, the steps whose effort reached its limit;
    :param protective_stop: the plant's stop (reason, time_s, step), None if none;
    :param failure: what failed in the software, None if nothing;
    :param time_past_bound: how long eps was past delta (1 + DELTA_TOLERANCE) [s];
    :param record: the run's completeness (:func:`record_reason`), None if not known;
    :param timing: a realtime run's rate and late commands (:func:`timing_reasons`);
    :param interrupted: how a stop signal ended the run ('stopped by SIGINT after 512
        steps'), None if none: the verdict ``interrupted`` unless the software failed or
        the plant stopped first.
    """
    reasons = []
    incomplete = record_reason(record) if record is not None else None
    late = timing_reasons(timing) if timing is not None else []
    if failure is not None:
        verdict = 'failed'
        reasons.append(failure)
    elif protective_stop:
        verdict = 'protective_stop'
        reasons.append(f"protective stop at {protective_stop['time_s']:.3f} s: "
                       f"{protective_stop['reason']}")
    else:
        if interrupted is not None:
            reasons.append(interrupted)
        if eps_max > delta * (1.0 + DELTA_TOLERANCE):
            reasons.append(f'eps max {eps_max / delta:.2f} delta for {time_past_bound:.3f} s')
        for role, steps in steps_at_limit.items():
            if steps:
                reasons.append(f'{role} at a torque limit in {steps} steps')
        reasons.extend(([incomplete] if incomplete else []) + late)
        verdict = ('interrupted' if interrupted is not None
                   else 'degraded' if reasons else 'within_bounds')
    result = {'verdict': verdict, 'reasons': reasons,
              'eps_max_in_delta': eps_max / delta if delta > 0 else float('inf'),
              'leader_torque_ratio_max': torque_ratio_max,
              'steps_at_limit': dict(steps_at_limit), 'time_past_bound_s': time_past_bound,
              'delta_tolerance': DELTA_TOLERANCE,
              'protective_stop': dict(protective_stop) if protective_stop else None}
    if record is not None or timing is not None:       # a graph's run (run_report.py)
        result.update(incomplete=incomplete, timing_reasons=late)
    return result


def record_reason(record: Mapping[str, int]) -> str | None:
    """Return why a run's record is incomplete (None: it is whole).

    ``record``: ``steps`` the report's figures cover (the leader's answered states it
    holds), ``answered`` the states the leader answered (by the bag or the plant), and
    ``ticked`` the steps the plant took.
    """
    steps, answered, ticked = record['steps'], record['answered'], record['ticked']
    if steps >= answered:
        return None
    return (f'incomplete: {steps} of {ticked} steps (the leader answered {answered}; the '
            'report lacks the rest)')


def timing_reasons(timing: Mapping) -> list[str]:
    """Return why a realtime run's timing leaves its bounds (empty: it kept them).

    ``timing``: ``target_rate_hz``, ``achieved_rate_hz`` and ``late_fraction`` per arm (of
    the steps, late and missing together: ``missed_fraction``).
    """
    reasons = []
    target, achieved = float(timing['target_rate_hz']), float(timing['achieved_rate_hz'])
    if achieved < target * (1.0 - RATE_TOLERANCE):
        reasons.append(f'rate {achieved:.0f} Hz of {target:.0f} Hz ({achieved / target * 100:.0f} '
                       f'%, below {(1.0 - RATE_TOLERANCE) * 100:.0f} %)')
    late = {role: fraction for role, fraction in timing['missed_fraction'].items()
            if fraction is not None and fraction > LATE_LIMIT}
    if late:
        listed = ', '.join(f'{role} {fraction * 100:.1f} %' for role, fraction in late.items())
        reasons.append(f'late commands {listed} (over {LATE_LIMIT * 100:.0f} %)')
    return reasons
