"""scripts/run_cell.py's command: the run its arguments ask for, its summary, its exit status."""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

from dualarm_control.estimation.estimate_status import STATUS_NAMES
from dualarm_control.verdict import EXIT_CODES
from dualarm_sim.bringup.live_view import connection_hint
from dualarm_sim.bringup.starter.cell_run import run
from dualarm_sim.bringup.starter.run_options import RunOptions
from dualarm_sim.bringup.starter.step_cost import cpu_rows
from dualarm_sim.scenario_check import parse_assignment

INTERRUPTED = EXIT_CODES['interrupted']   # a shell's for a process SIGINT ended: 128 + 2


def run_command(args: argparse.Namespace) -> int:
    """Run the cell as run_cell.py's parsed ``args`` ask; print the summary; return the code.

    The code is the verdict's (verdict.EXIT_CODES), 1 when the run could not start or
    failed at its start, INTERRUPTED when a stop signal ended it.
    """
    try:
        parameters: dict[str, dict] = {}
        for text in args.param:
            node, name, value = parse_assignment(text)
            parameters.setdefault(node, {})[name] = value
        bag = None if args.no_record else _bag_folder(args.bag or args.report / 'run')
        # the default bag, in the report folder the starter owns, is replaced run after run;
        # a --bag that exists is refused unless --overwrite
        overwrite = args.bag is None or args.overwrite
        if args.live is not None:
            print(f'run_cell: {connection_hint(port=args.live)}', file=sys.stderr, flush=True)
        report = run(RunOptions(scenario=args.scenario, strategy=args.strategy,
                                parameters=parameters,
                                duration=args.duration, report=args.report,
                                domain_id=args.domain_id, namespace=args.namespace,
                                progress=True,
                                bag=bag, overwrite=overwrite, composed=args.composed,
                                realtime=args.realtime,
                                control_period=None if args.rate is None else 1.0 / args.rate,
                                keep_rate=args.keep_rate, live=args.live,
                                allow_others=args.allow_others))
    except KeyboardInterrupt as interrupt:        # before any node was started
        print(f'run_cell: interrupted by {str(interrupt) or "SIGINT"} before the graph '
              'started', file=sys.stderr)
        return INTERRUPTED
    except (FileNotFoundError, ValueError, RuntimeError) as error:
        for line in str(error).splitlines():
            print(f'run_cell: {line}', file=sys.stderr)
        return 1
    if not report['steps'] and report['failure'] and not report['interrupted']:
        return _failed_at_start(report, args.report)
    rows = [
        ('scenario', Path(report['scenario']).stem),
        ('strategy', report['strategy']),
        ('clock', report['clock_mode']),
        ('physics', report['physics'] or 'unknown (the plant never said)'),
        ('simulated time', f"{report['sim_time_s']:.3f} s ({_steps_text(report['record'])})"),
        ('wall time', _wall_text(report)),
        *_realtime_rows(report['realtime']),
        *cpu_rows(report['cpu']),
        ('leader torque / limit, max', f"{report['leader_torque_over_limit_max']:.3f}"),
        ('leader steps at a limit', str(report['leader_steps_at_torque_limit'])),
        ('leader error max (eps)', f"{report['leader_position_error_max_m'] * 1e3:.4f} mm "
                                   f"(delta {report['delta_m'] * 1e3:.4f} mm)"),
        ('compensation active', f"{report['compensation_active_s']:.3f} s"),
        *_estimate_rows(report),
        ('verdict', _verdict_text(report['verdict'])),
    ]
    for name, value in rows:
        print(f'  {name:<28} {value}')
    if report['bag']:
        print(f"  bag                          {report['bag']} "
              f"({sum((report['messages_recorded'] or {}).values())} messages)")
    print(f'  written: {args.report}/report.json, run.png, <node>.log')
    if report['interrupted']:
        print(f"run_cell: interrupted by {report['interrupted']}: every node stopped",
              file=sys.stderr)
        return INTERRUPTED
    return EXIT_CODES[report['verdict']['verdict']]


def _bag_folder(path: Path) -> Path:
    """Return the bag folder for --bag (a name ending in .mcap: the folder of its stem)."""
    return path.with_suffix('') if path.suffix == '.mcap' else path


def _steps_text(record: dict) -> str:
    """Return the steps the figures cover, and of how many, when not all the plant took."""
    if record['steps'] == record['ticked']:
        return f"{record['steps']} steps"
    return (f"{record['steps']} of the plant's {record['ticked']} steps; the leader answered "
            f"{'these' if record['answered'] == record['steps'] else record['answered']}")


def _wall_text(report: dict) -> str:
    """Return the run's wall time in all and the simulation's rate while it stepped."""
    factor = report['real_time_factor']
    stepping = report['sim_time_s'] / factor if factor > 0 else float('nan')
    return (f"{report['wall_time_s']:.1f} s in all (start, run, stop); stepping "
            f"{stepping:.1f} s: x{factor:.2f} real time")


def _failed_at_start(report: dict, folder: Path) -> int:
    """Print why no step ran, with the FATAL lines of the nodes' logs; return 1."""
    print(f"run_cell: FAILED: {report['failure']}", file=sys.stderr)
    for log in sorted(folder.glob('*.log')):
        for line in log.read_text(errors='replace').splitlines():
            if line.startswith('[FATAL]'):
                print(f'run_cell: {log.stem}: {line}', file=sys.stderr)
    written = ', '.join(sorted(p.name for p in folder.iterdir()
                               if p.name in ('report.json', 'run.png')))
    print(f'  written: {folder}/{written or "nothing"} and the nodes\' logs')
    return EXIT_CODES['failed']


def _verdict_text(verdict: dict) -> str:
    reasons = '; '.join(verdict['reasons'])
    return verdict['verdict'] + (f': {reasons}' if reasons else '')


def _realtime_rows(realtime: dict | None) -> list[tuple[str, str]]:
    if realtime is None:
        return []
    fractions = ', '.join(f"{role} {realtime['late_fraction'][role] * 100:.1f} %"
                          for role in realtime['late_fraction']
                          if realtime['late_fraction'][role] is not None)
    missing = ', '.join(f'{role} {count}' for role, count in realtime['missing'].items())
    period = realtime['step_period_s']
    return [
        ('achieved rate', f"{realtime['achieved_rate_hz']:.0f} Hz of "
                          f"{realtime['target_rate_hz']:.0f} Hz ({realtime['steps']} steps)"),
        ('step period', f"{period['mean'] * 1e3:.3f} ms, jitter (std) "
                        f"{period['std'] * 1e3:.3f} ms, max {period['max'] * 1e3:.2f} ms"),
        ('late commands', fractions or 'none measured'),
        ('missing commands (held)', missing),
    ]


def _estimate_rows(report: dict) -> list[tuple[str, str]]:
    estimate, truth = report['load_estimate'], report['load_truth']
    if estimate is None:
        return [('load estimate', 'none published')]
    rows = [('load estimate', f"{estimate['mass_kg']:.4f} kg +- {estimate['std'][0]:.1g} "
                              f"({estimate['samples']} samples, "
                              f"{STATUS_NAMES.get(estimate['status'], estimate['status'])})")]
    if truth is not None:
        rows.append(('load true', f"{truth['mass_kg']:.4f} kg"))
    errors = report['load_estimate_error']
    if errors is not None:
        rows.append(('estimate error', f"mass {errors['mass_rel'] * 100:.3f} %, CoM "
                                       f"{errors['com_mm']:.3f} mm, inertia "
                                       f"{errors['inertia_rel'] * 100:.2f} %"))
    return rows
