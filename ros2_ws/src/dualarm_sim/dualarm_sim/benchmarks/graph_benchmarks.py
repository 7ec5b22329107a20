"""The whole graph's speed figures: scripts/run_cell.py runs, lockstep and realtime.

Each run is scripts/run_cell.py of a checkout (paper scenario, Strategy 2, --no-record, a
private ROS domain; the run's own figures, start-up excluded); each figure the median of
repeats (:func:`graph_figures` names them):
  lockstep_composed_rtf    lockstep at a 1 ms control period, every node in one process on
                           one executor (--composed): simulated over wall time; target >= 1
  lockstep_processes_rtf   the same with the five nodes as separate processes
  lockstep_*_steps_per_s   the same as control steps per wall second
  lockstep_*_over_inprocess  each over the twin's (closed_loop.run_scenario, the same
                           scenario and strategy, measured between the graph runs): what the
                           graph's transport costs, as a ratio that the machine's hour keeps
  {lockstep,realtime}_{composed,processes}_cpu_per_step_ms  CPU per control step of every
                           process of the run (the starter's and its monitor's included)
                           while the plant stepped (report.json's cpu.graph_per_step_ms)
  {...}_graph_over_twin    that over the twin's CPU per step for the same steps, timed by the
                           starter after the run (cpu.graph_over_twin): the graph's overhead
                           over its laws, the figure of issue 30's item 2 (None: a checkout
                           whose reports do not say)
  realtime_rate_hz         --realtime at the five processes' default rate (250 Hz): the
                           steps the plant achieved per second
  realtime_period_p50_ms, realtime_period_p99_ms  its wall-clock step period
  realtime_jitter_p50_ms, realtime_jitter_p99_ms  the period's deviation from the control
                           period
  realtime_late_fraction   steps that used a late command (one answering an older state) or
                           none (the drives held), the worse arm; realtime_late_by_arm each
  realtime_composed_*      the same with every node in one process (--composed --realtime,
                           1 kHz)
  realtime_{processes,composed}_{1000,500,250}hz  {'rate_over_target', 'late_fraction'} of
                           --realtime --rate HZ runs: the rate the graph keeps at each
  node_rss_mb              each node process's peak resident memory (VmHWM, read by the
                           starter just before it stopped the node) in the processes run;
                           target <= 150 each; composed_rss_mb the composed run's one process
  node_pss_mb              each node's proportional set size at that moment: RSS with the
                           pages of shared libraries (pinocchio, rclpy, numpy) divided among
                           the processes that map them
"""

import json
from pathlib import Path
import subprocess
import tempfile

from dualarm_sim.benchmarks.baseline_checkout import Checkout
from dualarm_sim.benchmarks.bench_figures import median_or_none
from dualarm_sim.benchmarks.core_benchmarks import bench_inprocess


def run_cell(options: list[str], env: dict[str, str], checkout: Checkout,
             timeout: float = 600.0) -> dict:
    """Run ``checkout``'s scripts/run_cell.py with ``options`` (no bag); return its report.

    ``--keep-rate`` is dropped for a checkout whose run_cell.py does not take it (one from
    before the rate check, which ran any rate as asked).
    """
    if '--keep-rate' in options and '--keep-rate' not in (
            checkout.root / 'scripts' / 'run_cell.py').read_text():
        options = [option for option in options if option != '--keep-rate']
    with tempfile.TemporaryDirectory() as folder:
        result = subprocess.run(
            checkout.command('run_cell.py', '--no-record', '--report', folder, *options),
            env=env, capture_output=True, text=True, timeout=timeout)
        report_path = Path(folder) / 'report.json'
        # a run that went to its end exits by its verdict: 0, 3 (degraded), 4 (stopped)
        if result.returncode not in (0, 3, 4) or not report_path.is_file():
            raise RuntimeError(f'run_cell.py {" ".join(options)} failed (exit '
                               f'{result.returncode}):\n{result.stdout}\n{result.stderr}')
        return json.loads(report_path.read_text())


def alternate(options: list[str], repeats: int, env: dict[str, str],
              checkouts: list[Checkout]) -> list[list[dict]]:
    """Return each checkout's reports of ``repeats`` runs, the checkouts taking turns."""
    reports: list[list[dict]] = [[] for _ in checkouts]
    for _ in range(repeats):
        for kept, checkout in zip(reports, checkouts, strict=True):
            kept.append(run_cell(options, env, checkout=checkout))
    return reports


def lockstep_figures(reports: list[dict]) -> dict:
    """Return the median real-time factor of lockstep runs, and each node's peak memory."""
    dt = reports[0]['sim_time_s'] / reports[0]['steps']
    rtf = median_or_none([r['real_time_factor'] for r in reports])
    memory: dict[str, dict[str, list]] = {'rss_mb': {}, 'pss_mb': {}}
    for report in reports:
        for kind, kept in memory.items():
            for name, value in (report.get(f'node_{kind}') or {}).items():
                kept.setdefault(name, []).append(value)
    return {'rtf': rtf, 'steps_per_s': rtf / dt, **cpu_figures(reports),
            **{kind: {name: max(values) for name, values in kept.items()}
               for kind, kept in memory.items()}}


def cpu_figures(reports: list[dict]) -> dict:
    """Return the median CPU per step of the graph and its ratio to the twin's (or None)."""
    cpu = [r['cpu'] for r in reports if r.get('cpu')]
    return {'cpu_per_step_ms': median_or_none([c['graph_per_step_ms'] for c in cpu]),
            'graph_over_twin': median_or_none([c['graph_over_twin'] for c in cpu
                                               if c['graph_over_twin'] is not None])}


def realtime_figures(reports: list[dict]) -> dict:
    """Return the median figures of --realtime runs."""
    runs = []
    for report in reports:
        realtime = report['realtime']
        period, steps = realtime['step_period_s'], realtime['steps']
        late = {role: (realtime['late'][role] + realtime['missing'][role]) / steps
                for role in realtime['late']}
        runs.append({
            'rate_hz': realtime['achieved_rate_hz'],
            'period_mean_ms': period['mean'] * 1e3,
            'period_std_ms': period['std'] * 1e3,
            'period_max_ms': period['max'] * 1e3,
            # p50 / p99 of the period and of |period - dt| (None from a plant without them)
            'period_p50_ms': period['p50'] * 1e3 if 'p50' in period else None,
            'period_p99_ms': period['p99'] * 1e3 if 'p99' in period else None,
            'jitter_p50_ms': (period['deviation_p50'] * 1e3 if 'deviation_p50' in period
                              else None),
            'jitter_p99_ms': (period['deviation_p99'] * 1e3 if 'deviation_p99' in period
                              else None),
            'late_fraction': max(late.values()),
            'late_by_arm': late,
            'missing': realtime['missing'],
        })
    result = {key: median_or_none([run[key] for run in runs]) for key in runs[0]
              if key not in ('late_by_arm', 'missing')}
    result.update(cpu_figures(reports))
    result['late_by_arm'] = {role: median_or_none([run['late_by_arm'][role] for run in runs])
                             for role in runs[0]['late_by_arm']}
    result['missing'] = runs[len(runs) // 2]['missing']
    return result


RATES = (1000, 500, 250)       # [Hz] the realtime rates of the sweep


def graph_figures(duration: float, repeats: int, env: dict[str, str],
                  checkouts: list[Checkout]) -> list[dict]:
    """Return each checkout's graph figures: lockstep composed and processes, realtime."""
    configurations = [
        ('composed', ['--duration', str(duration), '--composed']),
        ('processes', ['--duration', str(duration)]),
        ('realtime', ['--realtime', '--keep-rate', '--duration', str(duration)]),
        ('realtime_composed', ['--realtime', '--keep-rate', '--duration', str(duration),
                               '--composed'])]
    for rate in RATES:            # each rate as asked, whatever the rate check would say
        for mode, extra in (('processes', []), ('composed', ['--composed'])):
            configurations.append((f'realtime_{mode}_{rate}hz', [
                '--realtime', '--keep-rate', '--rate', str(rate), '--duration', str(duration),
                *extra]))
    runs = {name: alternate(options, repeats, env, checkouts)
            for name, options in configurations}
    inprocess = [median_or_none([bench_inprocess(duration, 'force_compensation')
                          for _ in range(repeats)])] * len(checkouts)
    figures = []
    for i in range(len(checkouts)):
        kept = _graph_figures(*(runs[name][i] for name, _ in configurations[:4]))
        kept['lockstep_inprocess_force_compensation_rtf'] = inprocess[i]
        for mode in ('composed', 'processes'):
            kept[f'lockstep_{mode}_over_inprocess'] = kept[f'lockstep_{mode}_rtf'] / inprocess[i]
        for name, _ in configurations[4:]:
            sweep = realtime_figures(runs[name][i])
            rate = float(name.split('_')[-1][:-2])
            kept[name] = {'rate_over_target': sweep['rate_hz'] / rate,
                          'late_fraction': sweep['late_fraction']}
        figures.append(kept)
    return figures


def _graph_figures(composed, processes, realtime, realtime_composed) -> dict:
    composed, processes = lockstep_figures(composed), lockstep_figures(processes)
    realtime = realtime_figures(realtime)
    realtime_composed = realtime_figures(realtime_composed)
    figures = {
        'lockstep_composed_rtf': composed['rtf'],
        'lockstep_composed_steps_per_s': composed['steps_per_s'],
        'lockstep_processes_rtf': processes['rtf'],
        'lockstep_processes_steps_per_s': processes['steps_per_s'],
        'realtime_rate_hz': realtime['rate_hz'],
        'realtime_period_p50_ms': realtime['period_p50_ms'],
        'realtime_period_p99_ms': realtime['period_p99_ms'],
        'realtime_period_std_ms': realtime['period_std_ms'],
        'realtime_period_max_ms': realtime['period_max_ms'],
        'realtime_jitter_p50_ms': realtime['jitter_p50_ms'],
        'realtime_jitter_p99_ms': realtime['jitter_p99_ms'],
        'realtime_late_fraction': realtime['late_fraction'],
        'realtime_late_by_arm': realtime['late_by_arm'],
        'realtime_missing_steps': realtime['missing'],
        'realtime_composed_rate_hz': realtime_composed['rate_hz'],
        'realtime_composed_period_p99_ms': realtime_composed['period_p99_ms'],
        'realtime_composed_jitter_p50_ms': realtime_composed['jitter_p50_ms'],
        'realtime_composed_jitter_p99_ms': realtime_composed['jitter_p99_ms'],
        'realtime_composed_late_fraction': realtime_composed['late_fraction'],
        'lockstep_composed_cpu_per_step_ms': composed['cpu_per_step_ms'],
        'lockstep_composed_graph_over_twin': composed['graph_over_twin'],
        'lockstep_processes_cpu_per_step_ms': processes['cpu_per_step_ms'],
        'lockstep_processes_graph_over_twin': processes['graph_over_twin'],
        'realtime_processes_cpu_per_step_ms': realtime['cpu_per_step_ms'],
        'realtime_processes_graph_over_twin': realtime['graph_over_twin'],
        'realtime_composed_cpu_per_step_ms': realtime_composed['cpu_per_step_ms'],
        'realtime_composed_graph_over_twin': realtime_composed['graph_over_twin'],
        'node_rss_mb': processes['rss_mb'],
        'node_pss_mb': processes['pss_mb'],
        'composed_rss_mb': composed['rss_mb'].get('composed'),
    }
    return figures
