"""Run the whole cell through one scenario: start, watch, stop, report (scripts/run_cell.py).

Each node is started from its installed executable exactly as
`ros2 run <pkg> <node> --ros-args --params-file ...` would, on a private ROS_DOMAIN_ID,
over UDP on 127.0.0.1 only, without shared memory (dds_environment). A monitor node in
this process listens to the loop's topics; once it has heard every one (every data path
is up) it calls /sim/start, follows the run to its last step, then stops every node with
SIGINT and checks their exit codes.

In lockstep (the default) the run ends when every loop topic has delivered the last step.
With ``realtime`` the plant steps on its wall-clock timer with whatever commands came, the
controllers answer without waiting for each other, and the run ends when the plant says
(``/sim/status``) that it reached the duration; the report then gives the rate it
achieved, its step period's jitter and the commands it found late or missing.

SIGINT, SIGTERM or SIGHUP (Ctrl-C, a kill, a closed terminal) at any moment stop the run:
they reach the starter alone (every node runs in a session of its own: processes.py),
which sends the nodes started so far SIGINT, then SIGKILL after 10 s (at once on a second
signal); the recorder goes last; the report says ``interrupted by SIG...``, and no
process is left behind.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
import os
from pathlib import Path
import subprocess
import sys
import time

from dualarm_control.exchange import to_nanoseconds
from dualarm_control.transport import scheduling
from dualarm_sim.bringup.starter import composed
from dualarm_sim.bringup.starter.dds_environment import (
    DomainLock,
    cell_environment,
    use_dds_environment,
)
from dualarm_sim.bringup.starter.monitor import Monitor, recording_target
from dualarm_sim.bringup.starter.node_arguments import (
    RunFiles,
    composed_arguments,
    live_view_command,
    node_command,
    recorder_command,
    starter_overrides,
    write_run_files,
)
from dualarm_sim.bringup.starter.processes import (
    Interruption,
    launch,
    process_usage,
    stop_processes,
)
from dualarm_sim.bringup.starter.run_options import RunOptions, prepare_outputs, resolve_run
from dualarm_sim.bringup.starter.run_plots import plot_run
from dualarm_sim.bringup.starter.run_progress import ProgressLines, progress_bar
from dualarm_sim.bringup.starter.run_report import write_report
from dualarm_sim.bringup.starter.step_cost import (
    BusyWatch,
    RatePlan,
    cpu_seconds,
    free_cores,
    physics_dt,
    plan_rate,
    stepping_cpu,
    twin_peak_step_cpu,
    twin_step_cpu,
    twin_values,
)
from dualarm_sim.bringup.starter.strangers import StrangerWatch, refusal
from dualarm_sim.scenario_check import CELL_NODES


def run(options: RunOptions) -> dict:
    """Run the cell; return the report (also written, with plots, to options.report).

    A stop signal before the first node is started raises KeyboardInterrupt; after that the
    run is stopped, cleaned up and reported with ``interrupted`` set. Before anything
    starts, the laws' step is timed in the twin (step_cost.py); a realtime rate this
    machine is predicted not to keep is lowered (the default rate) or refused (ValueError:
    a --rate without --keep-rate).
    """
    interruption = Interruption()
    interruption.install()
    try:
        options, scenario, duration, period = resolve_run(options)
        plan = _plan(options, scenario, duration, period)
        period = plan.period
        prepare_outputs(options)          # checked by resolve_run; a replaced bag cleared
        lock = DomainLock(options.domain_id, options.namespace)
        if options.progress:
            where = '' if options.namespace == '/' else f', namespace {options.namespace}'
            print(f'run_cell: ROS_DOMAIN_ID={lock.domain_id}{where}, discovery localhost only '
                  f'(to listen in: source scripts/env.sh; export ROS_DOMAIN_ID={lock.domain_id})',
                  file=sys.stderr, flush=True)
        try:
            return _run(options, scenario, duration, period, lock.domain_id, interruption,
                        plan)
        finally:
            lock.release()
    finally:
        interruption.restore()


def _plan(options: RunOptions, scenario: Path, duration: float, period: float) -> RatePlan:
    """Time the laws' step here (the twin); return the rate to run at, said when realtime.

    Every node's core object is built from the run's parameters as the node builds it, so
    a value only a model can check (an arm nobody has) is refused here, before any node
    starts. Lockstep keeps no rate: a few steps of the twin build and check them.
    """
    values = twin_values(scenario, options.parameters)
    watch = BusyWatch()
    step_cpu = (twin_peak_step_cpu(values, options.strategy, period, duration)
                if options.realtime else twin_step_cpu(values, options.strategy, period, 4))
    busy = watch.busy_elsewhere() if options.realtime else 0.0
    privileged = options.priorities and scheduling.may_run_realtime()
    plan = plan_rate(step_cpu, period, physics_dt(values), duration, options.composed,
                     requested=options.control_period is not None,
                     keep=options.keep_rate or not options.realtime,
                     cores=free_cores(options.composed, busy, privileged),
                     busy_elsewhere=busy)
    if options.realtime and plan.refused:
        raise ValueError(f'refused: {plan.message}')
    if options.realtime and options.progress:
        print(f'run_cell: {plan.message}', file=sys.stderr, flush=True)
    return plan


@dataclass
class _Graph:
    """What a run started (node processes, the recorder's, composed nodes) and its monitor."""

    monitor: Monitor
    bag: Path | None
    processes: list[tuple[str, subprocess.Popen]] = field(default_factory=list)
    recorder: subprocess.Popen | None = None
    in_process: list = field(default_factory=list)

    def pids(self) -> dict[str, int | str]:
        """Return every process of the run by name (the starter's own: 'self')."""
        pids: dict[str, int | str] = {name: p.pid for name, p in self.processes}
        if self.recorder is not None:
            pids['bag_recorder'] = self.recorder.pid
        pids['composed' if self.in_process else 'run_cell'] = 'self'
        return pids

    def died(self) -> list[str]:
        """Return the names of the processes that ended (the recorder's: bag_recorder)."""
        dead = [name for name, p in self.processes if p.poll() is not None]
        if self.recorder is not None and self.recorder.poll() is not None:
            dead.append('bag_recorder')
        return dead

    def recording_everything(self) -> bool:
        """Whether the recorder (if any) has written every loop topic, and an estimate.

        The estimate is latched: one the recorder subscribed to only once the estimator was
        gone, at a short run's end, would be lost.
        """
        if self.bag is None:
            return True
        counts = self.monitor.recorder_status()['messages']
        return all(counts.get(topic, 0) > 0 for topic in (*self.monitor.TOPICS,
                                                           '/load_estimate'))

    def recorded_to_the_end(self, target: Mapping[str, int]) -> bool:
        """Whether the recorder (if any, and alive) has written each topic up to ``target``."""
        if self.bag is None or self.died():
            return True
        newest = self.monitor.recorder_status()['newest_stamp_ns']
        return all(newest.get(topic, -1) >= target[topic] for topic in target)


def _run(options: RunOptions, scenario: Path, duration: float, period: float,
         domain_id: int, interruption: Interruption, plan: RatePlan) -> dict:
    """Start the cell, follow it to its end (or a failure, or a stop), stop it, report."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    steps = int(round(duration / period))
    env = cell_environment(domain_id)
    overrides = starter_overrides(options, duration, period)
    files = write_run_files(options, scenario, overrides)
    use_dds_environment(env)
    args = composed_arguments(options, files, overrides) if options.composed else None
    prioritized = options.realtime and options.priorities and not options.composed
    if options.realtime and options.priorities and options.composed:
        # the composed cell is one process: it runs as the plant (the clock) would, at
        # SCHED_RR where it may, before rclpy starts its threads, which inherit it
        scheduling.prioritize('plant_simulator')
    # the stop signals are this starter's (Interruption), not rclpy's: the context stays up
    # for the clean-up
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    monitor = Monitor(depth=2 * steps + 100, raw=not options.composed,
                      namespace=options.namespace)
    monitor.interruption = interruption
    graph = _Graph(monitor, options.bag)
    wall_start = time.monotonic()
    failure = None
    sim_wall = 0.0
    usage: dict[str, dict[str, float]] = {}    # each node process's peak RSS and CPU time
    scheduled: dict[str, str] = {}             # realtime: each process's priority class
    cpu_before: dict[str, float] = {}          # each process's CPU time at the plant's start
    cpu_after: dict[str, float] = {}           # ... and at its end
    try:
        _start(graph, options, files, overrides, env, interruption, prioritized)
        _wait_for_every_node(graph, options, domain_id)
        if prioritized:
            scheduled = _scheduling(graph)
        elif options.realtime and options.composed:
            scheduled = {'composed': scheduling.applied(os.getpid())}
        _start_plant(graph, options)
        cpu_before = cpu_seconds(graph.pids())
        sim_wall = _follow(graph, options, steps, period, duration, domain_id)
        cpu_after = cpu_seconds(graph.pids())
        _wait_for_the_recorder(graph, options, steps, period)
        if graph.died():
            failure = f'nodes died during the run: {graph.died()}'
    except KeyboardInterrupt:
        failure = f'interrupted by {interruption.received or "SIGINT"}'
        sim_wall = time.monotonic() - wall_start
    except (TimeoutError, RuntimeError, ValueError) as error:
        failure = str(error)
        sim_wall = time.monotonic() - wall_start
    finally:
        exits = _stop(graph, interruption, usage)
        scheduling.relinquish()          # composed: the report and the twin as ordinary work
    bad_exits = {name: code for name, code in exits.items() if code != 0}
    if bad_exits and failure is None:
        failure = f'nodes exited with errors: {bad_exits}'
    recorded = _read_bag(options, monitor)
    if options.composed:
        usage['composed'] = process_usage('self')
    ticked = int(monitor.plant_status().get('step', 0))
    cpu = None
    if cpu_after and ticked > 0:      # stepped to its end: the twin over the same steps
        twin = twin_step_cpu(twin_values(scenario, options.parameters), options.strategy,
                             period, ticked)
        cpu = stepping_cpu(cpu_before, cpu_after, ticked, sim_wall, twin, options.composed)
    report = write_report(options, scenario, monitor, steps, period, sim_wall,
                          time.monotonic() - wall_start, exits, failure, recorded,
                          interruption.received, usage, scheduled, cpu, plan)
    plot_run(monitor, options.report, steps,
             f"{Path(scenario).stem}, strategy {options.strategy}, "
             f"{'realtime' if options.realtime else 'lockstep'}")
    return report


def _start(graph: _Graph, options: RunOptions, files: RunFiles,
           overrides: Mapping[str, list[str]], env: Mapping[str, str],
           interruption: Interruption, prioritized: bool) -> None:
    """Start the cell: composed nodes, or the recorder's and every node's process.

    Each process is started and recorded in ``graph`` with the stop signals held, so that
    none is left behind unrecorded.
    """
    if options.composed:
        graph.in_process = composed.compose(graph.monitor, options.bag, files.described)
    if options.bag is not None and not options.composed:
        with interruption.deferred():
            graph.recorder = launch(
                recorder_command(options, files), env, options.report / 'bag_recorder.log',
                scheduling.preexec('bag_recorder') if prioritized else None)
    if options.live is not None:      # an observer (live_view.py): nice 10 in any mode
        with interruption.deferred():
            graph.processes.append(('live_view', launch(
                live_view_command(options), env, options.report / 'live_view.log',
                scheduling.preexec('live_view'))))
    for package, node in CELL_NODES if not options.composed else ():
        args = node_command(options, files, overrides, package, node)
        with interruption.deferred():
            graph.processes.append((node, launch(
                args, env, options.report / f'{node}.log',
                scheduling.preexec(node) if prioritized else None)))


def _wait_for_every_node(graph: _Graph, options: RunOptions, domain_id: int) -> None:
    """Wait until every data path is up and recorded; raise RuntimeError if a node died.

    Or if nodes it did not start publish the loop's topics (:mod:`strangers`; the nodes
    refuse such a topic, so its data path would never come up): RuntimeError naming them,
    unless ``allow_others``, which says them and goes on.
    """
    monitor = graph.monitor
    watch = StrangerWatch(monitor.node, _cell_nodes(), monitor.plant_status)

    def up_or_ended() -> bool:
        watch.look()
        return (monitor.heard_all(bool) and monitor.estimates
                and graph.recording_everything() and watch.settled()
                or graph.died() or (watch.found and not options.allow_others)
                or monitor.plant_status().get('running'))

    monitor.spin_until(up_or_ended, 60.0, 'every node (a first message on each loop topic '
                       'and an estimate, recorded)')
    if graph.died():
        raise RuntimeError(f'nodes died at start: {graph.died()} (see their logs in '
                           f'{options.report})')
    if monitor.plant_status().get('running'):
        start = monitor.node.resolve_service_name('sim/start')
        raise RuntimeError(f'the plant was started before the starter called {start}: by '
                           f'another caller on ROS_DOMAIN_ID {domain_id} (or autostart)')
    # a look now: every data path up, the graph has discovered every node of the cell
    found = watch.confirm(monitor.spin_a_little)
    if found and not options.allow_others:
        raise RuntimeError(refusal(found, domain_id, options.namespace))
    for line in found:
        print(f'run_cell: --allow-others: {line}', file=sys.stderr)


def _cell_nodes() -> set[str]:
    return {node for _, node in CELL_NODES}


def _scheduling(graph: _Graph) -> dict[str, str]:
    """Return the priority class each process runs with (transport/scheduling.py)."""
    scheduled = {name: scheduling.applied(p.pid) for name, p in graph.processes}
    if graph.recorder is not None:
        scheduled['bag_recorder'] = scheduling.applied(graph.recorder.pid)
    return scheduled


def _start_plant(graph: _Graph, options: RunOptions) -> None:
    """Freeze the heap and start the plant; a recording monitor then hears the tracking only.

    A run that records in separate processes: once started the monitor hears the tracking
    (its progress, and the lockstep's last step), the rest comes from the bag.
    """
    from dualarm_control.transport.runner import freeze_heap

    freeze_heap()
    graph.monitor.start_plant(30.0)
    if options.bag is not None and not options.composed:
        graph.monitor.narrow(('/leader/tracking',))


def _follow(graph: _Graph, options: RunOptions, steps: int, period: float,
            duration: float, domain_id: int) -> float:
    """Follow the run to its end, showing its progress; return its wall time [s].

    RuntimeError when a stranger starts publishing the loop's topics meanwhile (unless
    ``allow_others``): the run's figures would not be its own.
    """
    monitor, died = graph.monitor, graph.died
    watch = None if options.allow_others else StrangerWatch(monitor.node, _cell_nodes(),
                                                            monitor.plant_status)
    sim_start = time.monotonic()
    last = (steps - 1) * to_nanoseconds(period)
    tracking = monitor.messages['/leader/tracking']

    lines = None if sys.stderr.isatty() else ProgressLines()

    def tick(final=False):
        if watch is not None and watch.look():
            raise RuntimeError('a node the starter did not start joined the run: ' + refusal(
                watch.named(monitor.spin_a_little), domain_id, options.namespace))
        if options.progress:
            newest = max(tracking) * 1e-9 if tracking else 0.0
            if lines is None:
                progress_bar(newest, duration, time.monotonic() - sim_start)
            else:
                lines(newest, duration, time.monotonic() - sim_start, final)

    if options.realtime:
        # the plant steps on its own; it says when it reached the duration
        monitor.spin_until(lambda: monitor.plant_status().get('finished') or died(),
                           options.timeout, f'the plant to reach {duration:g} s', tick)
        monitor.spin_while_busy()           # the answers to its last states
    else:
        monitor.spin_until(lambda: monitor.heard_all(lambda kept: last in kept)
                           or monitor.plant_status().get('finished') or died(),
                           options.timeout, f'{steps} steps', tick)
        # the plant takes its last step once it has the last commands: its final word
        monitor.spin_until(lambda: monitor.plant_status().get('finished') or died(),
                           10.0, "the plant's final /sim/status")
        if monitor.plant_status().get('protective_stop'):
            monitor.spin_while_busy()       # the answers to the stop's last states
    sim_wall = time.monotonic() - sim_start
    # one that came as the run ended (the plant, first to see it, stopped the arms)
    found = watch.confirm(monitor.spin_a_little) if watch is not None else []
    if found:
        raise RuntimeError('a node the starter did not start joined the run: '
                           + refusal(found, domain_id, options.namespace))
    if options.progress:
        tick(final=True)
        if lines is None:
            sys.stderr.write('\n')
    return sim_wall


def _wait_for_the_recorder(graph: _Graph, options: RunOptions, steps: int,
                           period: float) -> None:
    """Wait until the recorder has written the run's last messages (recording_target)."""
    last = (steps - 1) * to_nanoseconds(period)
    target = recording_target(graph.monitor, options.realtime, last, to_nanoseconds(period))
    graph.monitor.spin_until(lambda: graph.recorded_to_the_end(target), 10.0,
                             'the recorder to write the last step')


def _stop(graph: _Graph, interruption: Interruption,
          usage: dict[str, dict[str, float]]) -> dict[str, int]:
    """Stop every process and composed node, the recorder last; return their exit codes."""
    import rclpy

    # from here on signals are only noted; a second one hurries the clean-up (SIGKILL)
    interruption.hold()
    exits: dict[str, int] = {}
    try:
        exits.update(stop_processes(graph.processes, interruption, usage))
        composed.drain(graph.monitor, graph.in_process)
        exits.update(composed.destroy(graph.monitor, graph.in_process))
    finally:
        if graph.recorder is not None:             # last, so it keeps the final messages
            exits.update(stop_processes([('bag_recorder', graph.recorder)], interruption,
                                        usage))
        graph.monitor.node.destroy_node()
        rclpy.try_shutdown()
    return exits


def _read_bag(options: RunOptions, monitor: Monitor) -> dict[str, int] | None:
    """Return the messages the run's bag holds by topic (None: no bag); fill the monitor in.

    The loop topics the monitor did not listen to come from the bag (Monitor.take_from_bag).
    """
    from dualarm_sim.bringup.bag import bag_layout, read_messages

    if options.bag is None or not bag_layout(options.bag).is_file():
        return None
    recorded: dict[str, int] = {}
    for topic, _, data, *_ in read_messages(options.bag, options.namespace):
        recorded[topic] = recorded.get(topic, 0) + 1
        monitor.take_from_bag(topic, data)
    return recorded
