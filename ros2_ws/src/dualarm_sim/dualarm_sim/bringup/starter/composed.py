"""The composed cell: every node in the starter's process, on the monitor's executor."""

from __future__ import annotations

import os
from pathlib import Path
import time

from dualarm_sim.bringup.starter.monitor import Monitor

# DUALARM_INTRA_PROCESS=off: the composed nodes talk over DDS as separate processes do (to
# measure what the bus buys: scripts/bench_infrastructure.py)
INTRA_PROCESS_VARIABLE = 'DUALARM_INTRA_PROCESS'


def compose(monitor: Monitor, bag: Path | None, described: Path) -> list:
    """Create every node in this process, on the monitor's executor (recorder last).

    The topics between them (and the monitor) go over an IntraProcessBus, not DDS (unless
    ``$DUALARM_INTRA_PROCESS`` is off).
    """
    import rclpy

    from dualarm_control.nodes.compensation_supervisor import CompensationSupervisor
    from dualarm_control.nodes.follower_force_controller import FollowerForceController
    from dualarm_control.nodes.leader_position_controller import LeaderPositionController
    from dualarm_control.nodes.load_estimator import LoadEstimatorNode
    from dualarm_control.transport import cdr_endpoints
    from dualarm_control.transport.intra_process import IntraProcessBus
    from dualarm_sim.nodes.plant_simulator import PlantSimulator

    nodes = [LeaderPositionController(), FollowerForceController(), CompensationSupervisor(),
             LoadEstimatorNode(), PlantSimulator()]
    if bag is not None:
        from dualarm_sim.bringup.bag_recorder import BagRecorder

        nodes.append(BagRecorder(parameter_overrides=[
            rclpy.parameter.Parameter('path', rclpy.Parameter.Type.STRING, str(bag)),
            rclpy.parameter.Parameter('run_file', rclpy.Parameter.Type.STRING,
                                      str(described))]))
    for node in nodes:
        cdr_endpoints.install(node)       # what stays on DDS (readers in other processes, latched)
    if os.environ.get(INTRA_PROCESS_VARIABLE, '') != 'off':
        monitor.bus = IntraProcessBus()
        monitor.bus.take_over([monitor.node] + nodes)
    for node in nodes:
        monitor.executor.add_node(node)
    return nodes


def drain(monitor: Monitor, nodes: list, quiet: float = 0.2, limit: float = 2.0) -> None:
    """Composed: let the in-process recorder take what is still queued for it.

    Spins until its message count has not grown for ``quiet`` seconds (at most ``limit``).
    """
    recorder = next((n for n in nodes if n.get_name() == 'bag_recorder'), None)
    if recorder is None:
        return
    deadline = time.monotonic() + limit
    last, since = -1, time.monotonic()
    while time.monotonic() < deadline:
        total = sum(recorder.counts.values())
        if total != last:
            last, since = total, time.monotonic()
        elif time.monotonic() - since > quiet:
            return
        monitor.spin_once(0.02)


def destroy(monitor: Monitor, nodes: list) -> dict[str, int]:
    """End every composed node in order (the recorder is the last); return 0 by name."""
    exits = {}
    for node in nodes:
        on_shutdown = getattr(node, 'on_shutdown', None)
        if on_shutdown is not None:
            on_shutdown()
        name = node.get_name()
        monitor.executor.remove_node(node)
        node.destroy_node()
        exits[name] = 0
    return exits
