"""Process priorities of a realtime cell: whose work the cores do first.

In real time nothing waits, so what counts is that a state's commands are back within a
control period while every other process shares the same cores. The starter (starter/)
gives each process it starts a class, as a hardware cell does with its real-time threads
(ros2_control's controller manager runs its loop under SCHED_FIFO where it may):

- ``clock``: plant_simulator, whose timer is the cell's clock (a hardware driver's bus
  cycle): SCHED_RR CLOCK_PRIORITY where the process may (root, CAP_SYS_NICE, an rtprio
  limit), else nice -10 where it may, else as it was;
- ``critical``: the path from a state to its commands (leader_position_controller,
  follower_force_controller, and on a real cell ros2_control_adapter): SCHED_RR
  CRITICAL_PRIORITY, else nice -10, else as it was;
- ``supervisor``: compensation_supervisor, whose output the arms use one period later:
  SCHED_RR SUPERVISOR_PRIORITY, else nice -5, else as it was;
- ``recorder``: bag_recorder, left as it was: niced, its reliable readers fell behind for
  good (the last 0.7 s of the tracking of a run missing from its bag, not repaired within
  10 s), and real-time it took the supervisor's core;
- ``estimator``: load_estimator, which nothing waits for within a period but whose
  estimate Strategy 1 shares the load by: nice -5, so that ordinary work on the machine
  cannot starve it; not real-time, where its solves would hold off the kernel's ordinary
  threads (docs/realtime.md, "Priorities");
- ``background``: anything else the starter runs: nice +10.

Threads a process starts later (DDS's receive threads among them) inherit its policy;
round-robin (SCHED_RR), not FIFO, so that threads of one process at one priority take
turns. Linux keeps 5 % of each period for ordinary processes (sched_rt_runtime_us), so a
real-time process that spins cannot freeze the machine. A node gives its threads back to
the ordinary policy before it tears down (:func:`relinquish`: a plant at SCHED_FIFO once
hung in rclpy's teardown until killed). :func:`applied` reads back what a process got,
for the report.
"""

from __future__ import annotations

import os

CLOCK_PRIORITY = 30
CRITICAL_PRIORITY = 20
SUPERVISOR_PRIORITY = 10
CLASSES = {
    'plant_simulator': 'clock',
    'leader_position_controller': 'critical',
    'follower_force_controller': 'critical',
    'ros2_control_adapter': 'critical',
    'compensation_supervisor': 'supervisor',
    'load_estimator': 'estimator',
    'bag_recorder': 'recorder',
}
SETTINGS = {   # class -> (SCHED_RR priority or None, nice where that cannot be had)
    'clock': (CLOCK_PRIORITY, -10),
    'critical': (CRITICAL_PRIORITY, -10),
    'supervisor': (SUPERVISOR_PRIORITY, -5),
    'estimator': (None, -5),
    'recorder': (None, 0),
    'background': (None, 10),
}


def prioritize(node: str) -> None:
    """Give the calling process ``node``'s class (in a child before exec: preexec_fn).

    Whatever the process may not have is left as it is; nothing here raises.
    """
    priority, nice = SETTINGS[CLASSES.get(node, 'background')]
    if priority is not None:
        try:
            os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(priority))
            return
        except OSError:
            pass
    if nice:
        try:
            os.nice(nice)
        except OSError:
            pass


def may_run_realtime() -> bool:
    """Whether processes this one starts may take SCHED_RR (CAP_SYS_NICE or an rtprio limit)."""
    import resource

    if resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= CLOCK_PRIORITY:
        return True
    try:
        with open('/proc/self/status', encoding='ascii') as status:
            effective = next(line for line in status if line.startswith('CapEff:'))
    except (OSError, StopIteration):
        return False
    return bool(int(effective.split()[1], 16) >> 23 & 1)       # CAP_SYS_NICE is bit 23


def relinquish() -> None:
    """Put every thread of this process back on the ordinary policy (nice kept)."""
    if os.sched_getscheduler(0) == os.SCHED_OTHER:
        return
    for task in os.listdir('/proc/self/task'):
        try:
            os.sched_setscheduler(int(task), os.SCHED_OTHER, os.sched_param(0))
        except OSError:
            pass


def preexec(node: str):
    """Return a ``preexec_fn`` that gives the child ``node``'s class."""
    return lambda: prioritize(node)


def applied(pid: int) -> str:
    """Return what process ``pid`` runs with: 'rr 20', 'nice -10', ... ('' when gone)."""
    try:
        policy = os.sched_getscheduler(pid)
        if policy in (os.SCHED_FIFO, os.SCHED_RR):
            name = 'fifo' if policy == os.SCHED_FIFO else 'rr'
            return f'{name} {os.sched_getparam(pid).sched_priority}'
        return f'nice {os.getpriority(os.PRIO_PROCESS, pid)}'
    except OSError:
        return ''
