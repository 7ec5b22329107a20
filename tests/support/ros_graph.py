"""Helpers for tests that run a real ROS 2 graph: private domains, processes, waiting."""

from __future__ import annotations

from collections.abc import Callable
import contextlib
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest

from dualarm_sim.bringup.starter.dds_environment import (
    DomainLock,
    localhost_environment,
    use_dds_environment,
)


@contextlib.contextmanager
def private_domain():
    """Hold a ROS_DOMAIN_ID that no other test process or cell on this machine holds.

    The starter's own lock (DomainLock: 100-199, one released long ago where it can).
    """
    lock = DomainLock()
    try:
        yield lock.domain_id
    finally:
        lock.release()


def graph_environment(domain_id: int) -> dict[str, str]:
    """Return os.environ for a process of a private graph: its domain, localhost only.

    The starter's DDS set-up (bringup/starter/dds_environment.py, localhost_environment): UDP on
    127.0.0.1, no shared memory, whatever the shell chose.
    """
    env = localhost_environment(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['PYTHONUNBUFFERED'] = '1'
    return env


@contextlib.contextmanager
def graph_context():
    """Yield an rclpy context on a private domain, with the starter's DDS set-up."""
    import rclpy

    with private_domain() as domain_id:
        use_dds_environment(graph_environment(domain_id))
        context = rclpy.Context()
        rclpy.init(context=context)
        try:
            yield context
        finally:
            rclpy.shutdown(context=context)


@contextlib.contextmanager
def graph_nodes(context, *names: str):
    """Yield plain rclpy nodes of these names on ``context``; destroy them after."""
    import rclpy

    made = [rclpy.create_node(name, context=context) for name in names]
    try:
        yield made
    finally:
        for node in made:
            node.destroy_node()


def start_python(script: Path, *args: str, env: dict[str, str]) -> subprocess.Popen:
    """Start a Python script of this environment as a process of the graph."""
    return subprocess.Popen([sys.executable, str(script), *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop(process: subprocess.Popen, timeout: float = 10.0) -> tuple[int, str]:
    """SIGINT a process as Ctrl-C would; return its exit code and output."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    try:
        output, _ = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        output, _ = process.communicate()
        pytest.fail(f'process {process.args} ignored SIGINT for {timeout} s:\n{output}')
    return process.returncode, output


def spin_until(executor, done: Callable[[], bool], timeout: float, what: str) -> None:
    """Spin ``executor`` until ``done()`` holds; fail with ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline:
            pytest.fail(f'timed out after {timeout} s waiting for {what}')
        executor.spin_once(timeout_sec=0.05)


ROOT = Path(__file__).resolve().parents[2]
INSTALL = ROOT / 'ros2_ws' / 'install'


def executable(package: str, node: str) -> Path:
    """Return the installed executable of a node, where `ros2 run` finds it."""
    return INSTALL / package / 'lib' / package / node


def share(package: str, *parts: str) -> Path:
    """Return a file of a package's installed share folder."""
    return INSTALL.joinpath(package, 'share', package, *parts)


def recorded_run(folder: Path, duration: float = 0.2) -> Path:
    """Record a default run of ``duration`` s (lockstep) with run_cell.py; return its bag."""
    run = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'run_cell.py'), '--duration',
                          str(duration), '--report', str(folder)], capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    return folder / 'run'


def start_node(package: str, node: str, env: dict[str, str], params_files=(),
               overrides=()) -> subprocess.Popen:
    """Start a node as `ros2 run package node --ros-args --params-file ... -p ...` would."""
    args = [str(executable(package, node)), '--ros-args']
    for path in params_files:
        args += ['--params-file', str(path)]
    for override in overrides:
        args += ['-p', override]
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


class Listener:
    """A node in the test process that keeps every message of some topics, by topic."""

    def __init__(self, env: dict[str, str], topics: dict[str, type], depth: int = 1000,
                 latched: tuple[str, ...] = ()):
        """Subscribe ``topics`` (reliable; transient local for those in ``latched``)."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        use_dds_environment(env)
        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('test_listener', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.messages: dict[str, list] = {topic: [] for topic in topics}
        self.stamps: dict[str, set[int]] = {topic: set() for topic in topics}
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
        kept = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
        for topic, msg_type in topics.items():
            self.node.create_subscription(
                msg_type, topic, lambda msg, topic=topic: self._keep(topic, msg),
                kept if topic in latched else qos)

    def _keep(self, topic: str, msg) -> None:
        self.messages[topic].append(msg)
        header = getattr(msg, 'header', None)
        if header is not None:
            self.stamps[topic].add(header.stamp.sec * 10 ** 9 + header.stamp.nanosec)

    def wait(self, done: Callable[[], bool], timeout: float, what: str) -> None:
        spin_until(self.executor, done, timeout, what)

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)

    def wait_for_first_messages(self, timeout: float = 30.0) -> None:
        """Wait until every listened topic has delivered a message.

        A message proves that its writer has matched this reader (a matched count on this
        side does not: the writer may not know the reader yet, and drops what it sends
        until then). An unstarted plant sends state 0 again and again, and every node
        answers it, so this returns once all data paths of the graph are up.
        """
        self.wait(lambda: all(self.messages.values()), timeout,
                  f'a first message on each of {list(self.messages)}')

    def start_plant(self, timeout: float = 30.0) -> None:
        """Call /sim/start of a plant_simulator started with autostart:=false."""
        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, '/sim/start')
        self.wait(client.service_is_ready, timeout, 'the /sim/start service')
        future = client.call_async(Trigger.Request())
        self.wait(future.done, timeout, 'the answer of /sim/start')
        assert future.result().success


def by_stamp(messages) -> list:
    """Return messages in stamp order, one per stamp (a resent state is answered twice)."""
    unique = {}
    for msg in messages:
        unique.setdefault(msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec, msg)
    return [unique[stamp] for stamp in sorted(unique)]


def run_lockstep_graph(env: dict[str, str], nodes: list[tuple[str, str, list, list]],
                       topics: dict[str, type], steps: int, timeout: float = 180.0,
                       stall: tuple[str, int, float] | None = None, raw: dict | None = None):
    """Run a lockstep graph for ``steps`` steps and return each topic's messages by stamp.

    ``nodes`` are (package, executable, params files, overrides); the plant_simulator among
    them must have autostart:=false. Every node must exit 0 on SIGINT. ``stall``: (node,
    stamp [ns], seconds): once a listened topic reached the stamp, that node's process is
    stopped (SIGSTOP) for the seconds, then continued (a machine stalling it). ``raw``: a
    dict given to be filled with every message heard, by topic (resends included).
    """
    listener = Listener(env, topics, depth=4 * steps)
    processes = [start_node(package, node, env, files, overrides)
                 for package, node, files, overrides in nodes]
    stalled = {}                       # 'stopped' / 'continued': time.monotonic() of each
    by_name = {node: process for (_, node, _, _), process in zip(nodes, processes,
                                                                   strict=True)}

    def stall_now() -> None:
        if stall is None or 'continued' in stalled:
            return
        name, at, seconds = stall
        if 'stopped' not in stalled and any(at in s for s in listener.stamps.values()):
            by_name[name].send_signal(signal.SIGSTOP)
            stalled['stopped'] = time.monotonic()
        elif 'stopped' in stalled and time.monotonic() - stalled['stopped'] > seconds:
            by_name[name].send_signal(signal.SIGCONT)
            stalled['continued'] = time.monotonic()

    try:
        listener.wait_for_first_messages()
        listener.start_plant()
        last = (steps - 1) * 1_000_000

        def done() -> bool:
            stall_now()
            return (all(last in listener.stamps[t] for t in listener.stamps)
                    or any(p.poll() is not None for p in processes))

        listener.wait(done, timeout, f'{steps} lockstep steps (got '
                      f'{ {t: len(s) for t, s in listener.stamps.items()} })')
        assert all(p.poll() is None for p in processes), [stop(p)[1] for p in processes]
        assert stall is None or 'continued' in stalled, 'the stall did not happen'
    finally:
        if 'stopped' in stalled and 'continued' not in stalled:
            by_name[stall[0]].send_signal(signal.SIGCONT)
        listener.close()
        results = [stop(p) for p in processes]
    for code, output in results:
        assert code == 0, output
    if raw is not None:
        raw.update(listener.messages)
    messages = {topic: by_stamp(listener.messages[topic])[:steps] for topic in topics}
    for topic, received in messages.items():
        stamps = [m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec for m in received]
        assert stamps == [k * 1_000_000 for k in range(steps)], topic   # all, in order
    return messages


def lockstep_cell(scenario: Path, *plant_overrides: str) -> dict[str, tuple[str, list, list]]:
    """Return the five nodes of a lockstep cell as (package, params files, overrides) by name.

    As the starter runs them (node_arguments.py): the plant waits for /sim/start and
    runs long (a test stops it), both arms wait for the supervisor's wrenches of the step
    before.
    """
    from dualarm_sim.bringup.starter.node_arguments import LOCKSTEP_WAITS

    plant_defaults = share('dualarm_sim', 'config', 'plant_simulator.yaml')
    nodes = {'plant_simulator': ('dualarm_sim', [plant_defaults, scenario],
                                 ['autostart:=false', 'duration:=600.0', *plant_overrides])}
    for name in ('leader_position_controller', 'follower_force_controller',
                 'compensation_supervisor', 'load_estimator'):
        nodes[name] = ('dualarm_control', [scenario],
                       list(LOCKSTEP_WAITS.get(f'dualarm_control/{name}', [])))
    return nodes

