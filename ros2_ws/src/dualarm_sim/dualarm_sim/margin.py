"""How much later than measured a realtime graph may answer before the laws fail (no ROS).

For a scenario and a strategy: the twin in lockstep (the reference), then under a fitted
timing model (dualarm_sim/timing.py) with every latency scaled by 0, 0.5, 1, 2, ... (1:
what the graph showed). A run holds when its leader torque ratio is at most RATIO_TOLERANCE
over lockstep's, its eps at most EPS_TOLERANCE over lockstep's plus EPS_ALLOWANCE, and its
verdict (dualarm_control/verdict.py) is lockstep's: the graph's timing may make a run no
worse than lockstep (better is not a failure: at 4 ms lockstep's fixed one-step delay of
the supervisor's wrench can ring more than the graph's varied one). The margin is the
largest scale below the first that fails, and what that means: the p99 of the leader's
latency there; :func:`table` renders the sweeps as markdown.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from dualarm_sim.closed_loop import run_scenario
from dualarm_sim.timing import TimingModel

RATIO_TOLERANCE = 0.10
EPS_TOLERANCE = 0.10
EPS_ALLOWANCE = 2e-5          # [m]: eps may be 0.02 mm more than 10 % over lockstep's
SCALES = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0)


def figures(summary: Mapping[str, Any]) -> dict[str, Any]:
    """Return a twin run's figures the margin compares: ratio, eps, verdict, late."""
    return {'ratio': summary['leader_torque_over_limit_max'],
            'eps_m': summary['leader_position_error_max_m'],
            'verdict': summary['verdict']['verdict'],
            'late': dict(summary['late']), 'missing': dict(summary['missing'])}


def holds(run: Mapping[str, Any], reference: Mapping[str, Any]) -> bool:
    """Whether a run's figures are within the tolerances of the reference's."""
    return (run['ratio'] <= (1.0 + RATIO_TOLERANCE) * reference['ratio']
            and run['eps_m'] <= (1.0 + EPS_TOLERANCE) * reference['eps_m'] + EPS_ALLOWANCE
            and run['verdict'] == reference['verdict'])


def sweep(values: Mapping, strategy: str, model: TimingModel,
          scales: Iterable[float] = SCALES, seeds: Iterable[int] = (0, 1),
          duration: float | None = None) -> dict[str, Any]:
    """Return lockstep's figures, each scale's (the worst seed's), and the margin."""
    period = model.control_period
    reference = figures(run_scenario(values, duration, strategy, control_period=period))
    rows, margin, fails = [], None, None
    for scale in scales:
        scaled = model.scaled(scale)
        runs = [figures(run_scenario(values, duration, strategy, control_period=period,
                                     timing=scaled, seed=seed)) for seed in seeds]
        worst = max(runs, key=lambda r: (not holds(r, reference), r['ratio']))
        row = {'scale': scale, 'leader_latency_p99_s': scaled.leader.percentile(99),
               'holds': all(holds(r, reference) for r in runs), **worst}
        rows.append(row)
        if row['holds'] and fails is None:
            margin = row
        elif not row['holds'] and fails is None:
            fails = row
    return {'strategy': strategy, 'control_period': period, 'lockstep': reference,
            'runs': rows, 'holds_to': margin, 'fails_at': fails}


def table(results: list[dict], model: TimingModel) -> str:
    """Return the markdown table of the sweeps."""
    p99 = model.leader.percentile(99) * 1e3
    lines = [f"Timing model: {model.source}; the leader's latency p99 at 1x: {p99:.2f} ms. "
             f"Holds: ratio at most {RATIO_TOLERANCE:.0%} over lockstep's, eps at most "
             f"{EPS_TOLERANCE:.0%} + {EPS_ALLOWANCE * 1e3:g} mm over, and lockstep's verdict, "
             'for both seeds.', '',
             '| scenario | strategy | lockstep: ratio; eps; verdict | at 1x: ratio; eps; late '
             '(L/F) | holds to | first fails at |', '|---|---|---|---|---|---|']
    for r in results:
        lock = r['lockstep']
        one = next(row for row in r['runs'] if row['scale'] == 1.0)
        held, fails = r['holds_to'], r['fails_at']
        held_text = ('-' if held is None else
                     f"x{held['scale']:g} (p99 {held['leader_latency_p99_s'] * 1e3:.1f} ms)")
        fail_text = (f'beyond x{SCALES[-1]:g}' if fails is None else
                     f"x{fails['scale']:g} (p99 {fails['leader_latency_p99_s'] * 1e3:.1f} ms):"
                     f" {fails['ratio']:.3f}; {fails['eps_m'] * 1e3:.3f} mm; {fails['verdict']}")
        lines.append(
            f"| {r['scenario']} | {r['strategy']} | {lock['ratio']:.3f}; "
            f"{lock['eps_m'] * 1e3:.3f} mm; {lock['verdict']} | {one['ratio']:.3f}; "
            f"{one['eps_m'] * 1e3:.3f} mm; {one['late']['leader']}/{one['late']['follower']}"
            f" {'' if one['holds'] else '(fails)'} | {held_text} | {fail_text} |")
    return '\n'.join(lines) + '\n'
