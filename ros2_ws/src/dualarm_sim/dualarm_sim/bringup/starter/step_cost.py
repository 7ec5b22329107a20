"""What a control step costs on this machine now, and the realtime rate it can keep.

Before a realtime run the starter steps the cell's laws in the twin
(``dualarm_sim.closed_loop``: every node's core object in one loop, no ROS) over the first
two seconds of the run's own scenario, strategy and period, and takes the CPU time a step
costs where it is busiest (:func:`twin_peak_step_cpu`): the same laws on the same machine
in the same minute as the graph about to run, so a slow hour shows in it. The graph costs
more than its laws (messages, DDS, the executor, the recorder, the monitor):
GRAPH_OVERHEAD, the ratio of the graph's CPU per step to the twin's that
``scripts/bench.py`` measures (docs/performance.md). The predicted load is that CPU per
period over the cores the graph can use now (:func:`free_cores`: one for a composed cell,
whose nodes share one thread, every core for five processes; less what other work keeps
busy while the twin is timed, unless the loop's processes may take real-time priority over
it): a realtime run whose predicted load passes LOAD_LIMIT does not keep its rate
(:func:`plan_rate`).

After the run the starter measures what the graph really spent (each process's user +
system time over the steps, :func:`stepping_cpu`) and, once every node has stopped, times
the twin over the same steps for the graph's overhead.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import os
from pathlib import Path
import time
from typing import Any

from dualarm_sim.bringup.starter.processes import process_cpu_seconds

# the graph's CPU per control step over the twin's for the same steps, rounded up from what
# bench.py's {lockstep,realtime}_*_graph_over_twin and the runs of docs/realtime.md gave
# (five processes 8-10x, composed 1.6-3.2x): a prediction, which each run's report checks
GRAPH_OVERHEAD = {'processes': 10.0, 'composed': 3.5}
LOAD_LIMIT = 0.8        # the predicted share of the usable cores a realtime run may take
MIN_FREE_CORES = 0.5    # what ordinary processes keep of a machine other work keeps busy
BUSY_WINDOW = 0.25      # [s] at least this long the machine's other work is watched
# [Hz] the rates a default rate may be lowered to: no slower than 200 Hz, for the laws'
# gains hold at 4-5 ms and not at 10 ms (the twin: paper_section4 and lift_and_carry both
# end in a protective stop at 100 Hz); slower than that the run is refused instead
CANDIDATE_RATES = (1000.0, 500.0, 250.0, 200.0)
WARMUP_STEPS = 20       # steps of the twin not counted (first calls, caches)
CALIBRATION_TIME = 2.0  # [s] of the run the rate check steps in the twin (lift-off included)
WINDOW_STEPS = 25       # steps over which the rate check takes a mean ...
PEAK_QUANTILE = 0.9     # ... and the quantile of those means it plans with


@dataclass(frozen=True)
class RatePlan:
    """The rate a realtime run will use, and why."""

    period: float                # [s] the control period to run at
    requested_period: float      # [s] the one asked for (or the default)
    twin_step_cpu: float         # [s] CPU of one step of the laws (the twin), here and now
    predicted_load: float        # [1] of the usable cores, at ``period``
    cores: float                 # the cores the graph can use now (free_cores)
    busy_elsewhere: float        # the cores other work kept busy while the twin was timed
    refused: bool                # the requested rate is not kept and was not lowered
    message: str                 # one line for the user


def twin_step_cpu(values: Mapping[str, Mapping[str, Any]], strategy: str, period: float,
                  steps: int) -> float:
    """Return the CPU time [s] one control step of the scenario's laws takes here, now.

    ``values``: every node's parameters (closed_loop.scenario_values with the run's -p);
    the twin steps ``steps`` periods of ``period`` from the start, the first of them
    (WARMUP_STEPS, at most a quarter) not counted: the mean over a whole run.
    """
    marks = _twin_marks(values, strategy, period, steps)
    return (marks[-1] - marks[0]) / (len(marks) - 1)


def twin_peak_step_cpu(values: Mapping[str, Mapping[str, Any]], strategy: str,
                       period: float, duration: float) -> float:
    """Return what a step of the laws costs here now where the run is busiest [s of CPU].

    The twin steps CALIBRATION_TIME of the run (at most its ``duration``); the figure is
    the PEAK_QUANTILE of the mean step over windows of WINDOW_STEPS: a run's laws cost more
    once the load is lifted and estimated than at its start, and a realtime run must keep
    its rate through its busiest stretch.
    """
    steps = max(2 * WINDOW_STEPS, int(round(min(duration, CALIBRATION_TIME) / period)))
    marks = _twin_marks(values, strategy, period, steps)
    windows = sorted((marks[k + WINDOW_STEPS] - marks[k]) / WINDOW_STEPS
                     for k in range(len(marks) - WINDOW_STEPS))
    if not windows:
        return (marks[-1] - marks[0]) / (len(marks) - 1)
    return windows[min(len(windows) - 1, int(PEAK_QUANTILE * len(windows)))]


def _twin_marks(values: Mapping[str, Mapping[str, Any]], strategy: str, period: float,
                steps: int) -> list[float]:
    """Return the process CPU time at each step of the twin, after its first ones."""
    from dualarm_sim.closed_loop import run_scenario

    marks: list[float] = []
    run_scenario(values, duration=steps * period, strategy=strategy, control_period=period,
                 on_step=lambda record: marks.append(time.process_time()))
    counted = marks[min(WARMUP_STEPS, len(marks) // 4):]
    if len(counted) < 2:
        raise RuntimeError(f'the twin answered {len(marks)} steps; cannot time a step')
    return counted


def usable_cores(composed: bool) -> int:
    """Return how many cores the graph's work can spread over (composed: one thread)."""
    return 1 if composed else max(1, len(os.sched_getaffinity(0)))


def free_cores(composed: bool, busy_elsewhere: float, privileged: bool) -> float:
    """Return the cores the graph can count on now.

    ``busy_elsewhere``: the cores other processes kept busy (:class:`BusyWatch`);
    ``privileged``: the loop's processes may take real-time priority, ahead of that work
    (transport/scheduling.py). Otherwise they share the machine with it at the same priority,
    and keep at least MIN_FREE_CORES.
    """
    cores = float(usable_cores(composed))
    if privileged:
        return cores
    return max(min(cores, (os.cpu_count() or 1) - busy_elsewhere), MIN_FREE_CORES)


class BusyWatch:
    """How many cores other processes keep busy, over a stretch of this process's work."""

    def __init__(self) -> None:
        """Start watching: the machine's busy time and this process's CPU time now."""
        self._start = (_machine_jiffies(), time.process_time(), time.monotonic())

    def busy_elsewhere(self) -> float:
        """Return the cores busy with other work since the start (after BUSY_WINDOW)."""
        (busy0, total0), cpu0, wall0 = self._start
        time.sleep(max(0.0, BUSY_WINDOW - (time.monotonic() - wall0)))
        busy1, total1 = _machine_jiffies()
        wall = time.monotonic() - wall0
        if total1 <= total0 or wall <= 0:
            return 0.0
        cores = os.cpu_count() or 1
        busy = (busy1 - busy0) / (total1 - total0) * cores       # cores busy, all processes
        return max(0.0, busy - (time.process_time() - cpu0) / wall)


def _machine_jiffies() -> tuple[int, int]:
    """Return the machine's busy and total CPU time so far (/proc/stat, clock ticks)."""
    with open('/proc/stat', encoding='ascii') as stat:
        fields = [int(value) for value in stat.readline().split()[1:8]]
    idle = fields[3] + fields[4]                  # idle and iowait
    return sum(fields) - idle, sum(fields)


def predicted_load(step_cpu: float, period: float, composed: bool, cores: float) -> float:
    """Return the share of ``cores`` the graph would take at ``period`` [1]."""
    overhead = GRAPH_OVERHEAD['composed' if composed else 'processes']
    return step_cpu * overhead / (period * cores)


def plan_rate(step_cpu: float, period: float, dt: float, duration: float, composed: bool,
              requested: bool, keep: bool, cores: float | None = None,
              busy_elsewhere: float = 0.0) -> RatePlan:
    """Return the rate to run at: ``period``, or a slower one this machine keeps.

    ``requested``: the user asked for this rate (--rate): refused when it is not kept,
    unless ``keep`` (--keep-rate); otherwise (the default rate) lowered to the fastest of
    CANDIDATE_RATES whose period is a whole number of physics steps ``dt`` and divides the
    run's ``duration``, and whose predicted load is within LOAD_LIMIT. The step's cost is
    taken as ``step_cpu`` at every rate (the laws cost about the same at any period; at a
    longer one the plant integrates more physics steps, which the prediction leaves out).
    ``cores``: what the graph can count on (:func:`free_cores`; None: every usable core),
    ``busy_elsewhere`` what other work kept busy, for the message.
    """
    cores = float(usable_cores(composed)) if cores is None else cores
    load = predicted_load(step_cpu, period, composed, cores)
    what = 'composed' if composed else 'five processes'
    free = (f' free now (other work keeps {busy_elsewhere:.1f} busy)'
            if busy_elsewhere >= 0.1 else '')
    said = (f'a step of the laws costs {step_cpu * 1e3:.2f} ms of CPU here now; {what} at '
            f'{1.0 / period:g} Hz would take about {load * 100:.0f} % of the {cores:.1f} '
            f'core{"s" if cores != 1 else ""}{free}')
    plan = dict(requested_period=period, twin_step_cpu=step_cpu, cores=cores,
                busy_elsewhere=busy_elsewhere)
    if load <= LOAD_LIMIT or keep:
        suffix = '' if load <= LOAD_LIMIT else (
            f' (over {LOAD_LIMIT * 100:.0f} %: expect late commands; run as asked, '
            '--keep-rate)')
        return RatePlan(period=period, predicted_load=load, refused=False,
                        message=said + suffix, **plan)
    kept = [1.0 / rate for rate in CANDIDATE_RATES
            if 1.0 / rate > period and _whole_steps(1.0 / rate, dt)
            and _whole_steps(duration, 1.0 / rate)
            and predicted_load(step_cpu, 1.0 / rate, composed, cores) <= LOAD_LIMIT]
    slower = kept[0] if kept else None
    if requested or slower is None:
        hint = (f'; --rate {1.0 / slower:g} is kept' if slower is not None
                else '; no rate of ' + ', '.join(f'{r:g}' for r in CANDIDATE_RATES)
                + ' Hz is')
        return RatePlan(period=period, predicted_load=load, refused=True,
                        message=f'{said}, over {LOAD_LIMIT * 100:.0f} %{hint} (or '
                                '--keep-rate to run it anyway)', **plan)
    return RatePlan(period=slower,
                    predicted_load=predicted_load(step_cpu, slower, composed, cores),
                    refused=False, message=f'{said}, over {LOAD_LIMIT * 100:.0f} %: running '
                                           f'at {1.0 / slower:g} Hz instead', **plan)


def _whole_steps(period: float, dt: float) -> bool:
    steps = period / dt
    return abs(steps - round(steps)) < 1e-9 and round(steps) >= 1


def physics_dt(values: Mapping[str, Mapping[str, Any]]) -> float:
    """Return the plant's physics step [s] of a run's parameters (its default if unset)."""
    from dualarm_sim.simulator_parameters import SIMULATOR_PARAMETERS

    default = next(spec.default for spec in SIMULATOR_PARAMETERS if spec.name == 'dt')
    return float(values.get('plant_simulator', {}).get('dt', default))


def twin_values(scenario: Path, parameters: Mapping[str, Mapping[str, Any]]
                ) -> dict[str, dict[str, Any]]:
    """Return every node's parameters for the twin: the scenario's, then the run's -p."""
    from dualarm_sim.closed_loop import scenario_values

    values = scenario_values(scenario)
    for node, section in parameters.items():
        values.setdefault(node, {}).update(section)
    return values


def cpu_seconds(pids: Mapping[str, int | str]) -> dict[str, float]:
    """Return each process's user + system CPU time so far [s] (threads included).

    ``pids``: by name, a process id or 'self'; a process that is gone is left out.
    """
    seconds = {}
    for name, pid in pids.items():
        try:
            seconds[name] = process_cpu_seconds(pid)
        except OSError:
            continue
    return seconds


def stepping_cpu(before: Mapping[str, float], after: Mapping[str, float], steps: int,
                 wall: float, twin: float | None, composed: bool) -> dict[str, Any]:
    """Return what the graph spent per control step while it stepped (report.json's 'cpu').

    ``before``, ``after``: :func:`cpu_seconds` at the plant's start and at its last step;
    ``steps``: the steps the plant took between; ``wall``: the wall time between [s];
    ``twin``: :func:`twin_step_cpu` over the same steps (None: not measured).
    """
    per_step = {name: (after[name] - before[name]) / steps * 1e3
                for name in after if name in before} if steps > 0 else {}
    total = sum(per_step.values())
    cores = usable_cores(composed)
    return {
        'steps': steps,
        'per_step_ms': per_step,                 # each process's CPU per control step
        'graph_per_step_ms': total,
        'twin_per_step_ms': None if twin is None else twin * 1e3,
        'graph_over_twin': total / (twin * 1e3) if twin else None,
        # the graph's CPU per second of stepping over the machine's cores (all of them:
        # what is left for anything else) [1]
        'machine_load': total * 1e-3 * steps / (wall * os.cpu_count()) if wall > 0 else None,
        'usable_cores': cores,
    }


def cpu_rows(cpu: Mapping[str, Any] | None) -> Sequence[tuple[str, str]]:
    """Return the summary's rows of the graph's CPU per step (run_command.py)."""
    if not cpu or not cpu['per_step_ms']:
        return []
    nodes = ', '.join(f'{name} {value:.2f}' for name, value in
                      sorted(cpu['per_step_ms'].items(), key=lambda item: -item[1]))
    total = f"{cpu['graph_per_step_ms']:.2f} ms"
    if cpu['graph_over_twin'] is not None:
        total += (f" = {cpu['graph_over_twin']:.1f}x the twin's {cpu['twin_per_step_ms']:.2f}"
                  ' ms for the same steps')
    rows = [('CPU per step', total), ('  by process [ms]', nodes)]
    if cpu['machine_load'] is not None:
        rows.append(('machine load while stepping', f"{cpu['machine_load']:.0%} of "
                                                    f'{os.cpu_count()} cores'))
    return rows
