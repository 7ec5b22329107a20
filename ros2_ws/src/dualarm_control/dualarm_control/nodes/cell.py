"""Start the whole cell as separate processes, run one scenario, report on it.

Used by scripts/run_cell.py. Each node is started from its installed executable exactly as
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
the nodes started so far (in the starter's process group, so a terminal's Ctrl-C reaches
them too) get 2 s to end on their own, then SIGINT, then SIGKILL after 10 s (at once on a
second signal); the recorder goes last; the report says ``interrupted by SIG...``, and no
process is left behind.
"""

from __future__ import annotations

from collections.abc import Mapping
import contextlib
import dataclasses
from dataclasses import dataclass, field
import fcntl
import gc
import json
import math
import os
from pathlib import Path
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

import numpy as np

from dualarm_control.exchange import DEFAULT_CONTROL_PERIOD, to_nanoseconds
from dualarm_control.nodes import scheduling
from dualarm_control.supervisor import STRATEGIES
from dualarm_control.verdict import DELTA_TOLERANCE, run_verdict

INSTALL = Path(os.environ.get('DUALARM_ROOT', Path(__file__).resolve().parents[5])) \
    / 'ros2_ws' / 'install'
NODES = (  # (package, executable): the order they start in
    ('dualarm_control', 'leader_position_controller'),
    ('dualarm_control', 'follower_force_controller'),
    ('dualarm_control', 'compensation_supervisor'),
    ('dualarm_control', 'load_estimator'),
    ('dualarm_sim', 'plant_simulator'),
)
# parameters by node that make a controller wait for another node's output of the previous
# step: lockstep only (in realtime nobody waits, the plant takes what has come)
# The wall-clock timeouts are fault detectors; in lockstep a loaded machine can stall a
# process for more than their 0.5 s default, and a timeout that fires there changes the
# run (measured: a default run on a machine running two more graphs answered without the
# supervisor 11 times). 5 s keeps a lockstep run a function of its inputs.
LOCKSTEP_WAITS = {
    'dualarm_control/follower_force_controller': ['wait_for_compensation:=true',
                                                  'compensation_timeout:=5.0',
                                                  'wrench_timeout:=5.0'],
    'dualarm_control/leader_position_controller': ['wait_for_feedforward:=true',
                                                   'feedforward_timeout:=5.0'],
}
# realtime: the loop nodes answer the newest state only and wait for nobody (exchange.py)
REALTIME_SETTINGS = {
    'dualarm_control/follower_force_controller': ['clock_mode:=realtime',
                                                  'wait_for_compensation:=false'],
    'dualarm_control/leader_position_controller': ['clock_mode:=realtime',
                                                   'wait_for_feedforward:=false'],
    'dualarm_control/compensation_supervisor': ['clock_mode:=realtime'],
    # each estimate's work over three samples: no one 1 ms step carries it (composed, the
    # one it was due at took 1.0-1.3 ms with all of it)
    'dualarm_control/load_estimator': ['spread_estimate:=true'],
}
# five processes in real time exchange at 250 Hz (physics still at the scenario's dt): on a
# 2-core machine they keep that rate with <= 1 % late commands, not 500 Hz or 1 kHz
# (docs/realtime.md); composed keeps 1 kHz
REALTIME_PROCESSES_PERIOD = 0.004    # [s]
# The graph's DDS: Fast DDS over UDP on the loopback only, no shared memory (dds_environment).
# Fast DDS's shared-memory transport stalls every writer of a topic for seconds when a
# reader's process is SIGKILLed, and a restarted reader then gets nothing (Fast-DDS issue
# 5053; measured in tests/faults/test_kill_matrix.py). ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# cannot avoid it: rmw_fastrtps then adds its own shared-memory and UDP transports to
# whatever is configured (FASTDDS_BUILTIN_TRANSPORTS and XML profiles alike). Under
# SYSTEM_DEFAULT it leaves the participant to the XML profile, which confines it to
# 127.0.0.1 (config/fastdds_localhost.xml says how; docs/multi-host.md, "DDS transport": measured).
DDS_PROFILE = ('dualarm_control', 'config', 'fastdds_localhost.xml')
PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'     # Fast DDS 2.14 (Jazzy) reads this one
# what decides a process's DDS set-up (rcl, rmw_fastrtps, Fast DDS)
DDS_VARIABLES = ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS',
                 'ROS_LOCALHOST_ONLY', PROFILE_VARIABLE, 'FASTDDS_BUILTIN_TRANSPORTS',
                 'RMW_FASTRTPS_USE_QOS_FROM_XML')
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
STOP_TIMEOUT = 10.0    # [s] from SIGINT to SIGKILL
HANG_SIGNAL = signal.SIGUSR1   # runner.HANG_SIGNAL: a hung node writes its stacks to its log
HANG_DUMP_WAIT = 0.5   # [s] given to that before the SIGKILL
STOP_GRACE = 2.0       # [s] after a stop signal, for the nodes that had it too to end
CHECK_PERIOD = 1e-3    # [s] wall time between two checks of what the monitor waits for
DRAIN_BUDGET = 2e-2    # [s] composed: intra-process deliveries between two looks at DDS


def share(package: str, *parts: str) -> Path:
    """Return a file of an installed package's share folder."""
    return INSTALL.joinpath(package, 'share', package, *parts)


def scenario_path(name: str) -> Path:
    """Return a scenario file from a name (scenarios/<name>.yaml) or a path."""
    path = Path(name)
    if path.suffix in ('.yaml', '.yml'):
        if not path.is_file():
            raise FileNotFoundError(f'scenario file not found: {path}')
        return path
    candidate = share('dualarm_control', 'scenarios', f'{name}.yaml')
    if not candidate.is_file():
        known = sorted(p.stem for p in share('dualarm_control', 'scenarios').glob('*.yaml'))
        raise FileNotFoundError(f'unknown scenario {name!r}; known: {known}')
    return candidate


class DomainLock:
    """Hold a ROS_DOMAIN_ID no other cell or test on this machine holds (100-199).

    A cell in a namespace of its own on a ``requested`` id holds only that namespace of it:
    cells in other namespaces may share the domain (their names do not meet).
    """

    def __init__(self, requested: int | None = None, namespace: str = '/') -> None:
        """Take ``requested`` (if given and free) or the lowest free id."""
        ids = [requested] if requested is not None else list(range(100, 200))
        shared = requested is not None and namespace != '/'
        suffix = namespace.replace('/', '-') if shared else ''
        for domain_id in ids:
            handle = open(Path(tempfile.gettempdir()) /
                          f'dualarm-ros-domain-{domain_id}{suffix}.lock', 'w')
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                handle.close()
                continue
            self.domain_id, self._handle = domain_id, handle
            return
        held = f' (namespace {namespace})' if shared else ''
        raise RuntimeError(f'no free ROS domain id among {ids}{held}')

    def release(self) -> None:
        """Let the id go."""
        fcntl.flock(self._handle, fcntl.LOCK_UN)
        self._handle.close()


@dataclass
class RunOptions:
    """What scripts/run_cell.py was asked for."""

    scenario: str = 'paper_section4'
    strategy: str | None = None      # None: the scenario's (its supervisor's), else the default
    duration: float | None = None
    report: Path = Path('out/run')
    domain_id: int | None = None
    progress: bool = True
    timeout: float = 600.0
    bag: Path | None = None          # None: no recording
    composed: bool = False           # every node in this process, on one executor
    realtime: bool = False           # the plant on its wall-clock timer (clock_mode realtime)
    control_period: float | None = None   # [s] the exchange; None: the scenario's
    priorities: bool = True          # realtime: each process's class (nodes/scheduling.py)
    namespace: str = '/'             # the cell's: its nodes, topics and service under it
    live: int | None = None          # the Foxglove live view's port (nodes/live_view.py)
    extra: dict[str, list[str]] = field(default_factory=dict)
    # run_cell.py -p NODE.NAME:=VALUE, checked (scenario_check.parse_assignment): by node
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)


class Interruption:
    """SIGINT, SIGTERM and SIGHUP as KeyboardInterrupt, or held while children start or stop.

    While ``held`` a signal is only noted (``pending``); :meth:`deferred` raises it once the
    block is done, so that no child is started without being recorded. :meth:`hold` holds
    every later one (the clean-up, which a second signal only hurries).
    """

    def __init__(self) -> None:
        """Note no signal yet; nothing installed."""
        self.received: str | None = None     # the first signal's name
        self.count = 0                       # the stop signals received
        self.pending = False
        self.held = False
        self._previous: dict[int, object] = {}

    def install(self) -> None:
        """Take over the stop signals (only the main thread can; elsewhere, leave them)."""
        if threading.current_thread() is not threading.main_thread():
            return
        for number in STOP_SIGNALS:
            self._previous[number] = signal.signal(number, self._handler)

    def restore(self) -> None:
        """Give the stop signals back to their previous handlers."""
        for number, handler in self._previous.items():
            signal.signal(number, handler)
        self._previous.clear()

    def _handler(self, number, frame) -> None:
        del frame
        self.received = self.received or signal.Signals(number).name
        self.count += 1
        if self.held:
            self.pending = True
            return
        raise KeyboardInterrupt(self.received)

    def hold(self) -> None:
        """From now on, only note signals."""
        self.held = True

    @contextlib.contextmanager
    def deferred(self):
        """Hold signals inside the block; raise KeyboardInterrupt after it if one came.

        Nested in a held state (:meth:`hold`, or another block), it only keeps holding.
        """
        held = self.held
        self.held = True
        try:
            yield
        finally:
            self.held = held
        if self.pending and not held:
            self.pending = False
            raise KeyboardInterrupt(self.received)


def localhost_environment(env: Mapping[str, str]) -> dict[str, str]:
    """Return ``env`` set for a graph confined to this machine, over UDP on the loopback.

    ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT and the profile file DDS_PROFILE: no shared
    memory, every socket on 127.0.0.1, discovery by unicast to this domain's ports there.
    """
    profile = share(*DDS_PROFILE)
    if not profile.is_file():
        # without it SYSTEM_DEFAULT is Fast DDS's default: shared memory, and the whole LAN
        raise FileNotFoundError(f'the Fast DDS profile {profile} is missing: '
                                'run scripts/setup.sh')
    env = dict(env)
    for key in ('ROS_STATIC_PEERS', 'ROS_LOCALHOST_ONLY', 'RMW_FASTRTPS_USE_QOS_FROM_XML'):
        env.pop(key, None)   # peers and LOCALHOST_ONLY are ignored; QoS from XML shares memory
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'
    env[PROFILE_VARIABLE] = str(profile)
    return env


def dds_environment(env: Mapping[str, str]) -> dict[str, str]:
    """Return ``env`` with the cell's DDS set-up (localhost_environment) unless it chose its own.

    A caller chose its own with a Fast DDS profile file, or with a discovery range other than
    LOCALHOST (SUBNET across machines, say): that is kept as it is. Unset, LOCALHOST or
    ROS_LOCALHOST_ONLY=1 ask for this machine only, which the profile gives without shared
    memory; so do the set-up's own profile and range (scripts/env.sh), whatever range
    was exported after them in the localhost sense.
    """
    env = dict(env)
    scope = env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '')
    if env.get('ROS_LOCALHOST_ONLY') == '1':
        scope = 'LOCALHOST'      # rcl: it overrides the range
    profile = env.get(PROFILE_VARIABLE, '')
    if profile == str(share(*DDS_PROFILE)):
        # the set-up's own profile (a shell that sourced scripts/env.sh) is no choice of the
        # caller's, nor the range it set beside it: with LOCALHOST exported after it,
        # rmw_fastrtps would add its shared memory (measured: a dds.shm thread in every node)
        profile = ''
        if scope == 'SYSTEM_DEFAULT':
            scope = ''
    if profile or scope not in ('', 'LOCALHOST'):
        return env
    return localhost_environment(env)


def use_dds_environment(env: Mapping[str, str]) -> None:
    """Give this process the DDS set-up of ``env`` (before its first rclpy context).

    Fast DDS reads the profile file once, at the first participant of a process.
    """
    for key in DDS_VARIABLES:
        if key in env:
            os.environ[key] = env[key]
        else:
            os.environ.pop(key, None)


def _environment(domain_id: int) -> dict[str, str]:
    env = dds_environment(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['PYTHONUNBUFFERED'] = '1'
    return env


_CDR_STAMP = struct.Struct('<iI')    # builtin_interfaces/Time in little-endian CDR


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class Monitor:
    """The run's observer: every message of the loop's topics, kept by stamp.

    Over separate processes the loop's topics are taken raw (CDR bytes, the stamp read from
    the header) and deserialized after the run (:meth:`decoded`): the monitor listens to
    every step of eight topics and shares the machine's cores with the graph. A lockstep run
    that records need not: once the plant is started the monitor keeps listening to the
    tracking only (:meth:`narrow`; it has heard all eight at the start, the evidence that
    every data path is up) and :meth:`take_from_bag` fills in the others after the run from
    the recorder's bag (the recorder takes every message anyway; the monitor's own seven
    receptions a step cost the five-process graph 15-20 % of its speed). Composed
    (``raw=False``), the intra-process bus hands it the messages themselves; they stay to
    the end of the run (some 10^5 objects a second), so every FREEZE_EVERY of them what
    lives is frozen (runner.freeze_heap): else Python's collector visited them all again in
    every older collection (measured: 0.7 ms every 50 ms, and 20-40 ms full collections, in
    a composed --realtime run). Without a collection first: a young one before each freeze
    took 0.5-0.9 ms, every 64 steps of 1 ms, and the cell's steady state makes no cyclic
    garbage for it to find (none in 200 steps under gc.DEBUG_SAVEALL), so nothing is
    frozen that a collection would have freed.
    """

    FREEZE_EVERY = 512

    TOPICS = {
        '/leader/tracking': ('dualarm_msgs.msg', 'LeaderTracking'),
        '/compensation/status': ('dualarm_msgs.msg', 'CompensationStatus'),
        '/leader/wrench': ('geometry_msgs.msg', 'WrenchStamped'),
        '/follower/wrench': ('geometry_msgs.msg', 'WrenchStamped'),
        '/leader/joint_states': ('sensor_msgs.msg', 'JointState'),
        '/follower/compensation_wrench': ('geometry_msgs.msg', 'WrenchStamped'),
        '/leader/effort_command': ('sensor_msgs.msg', 'JointState'),
        '/follower/effort_command': ('sensor_msgs.msg', 'JointState'),
    }

    def __init__(self, depth: int, raw: bool = True, namespace: str = '/') -> None:
        """Create the node and its subscriptions (rclpy already initialised).

        In the cell's ``namespace``: the topics are kept under their names in the cell
        (``TOPICS``), subscribed to relative, so resolved in it.
        """
        import importlib

        import rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from dualarm_control.nodes.runner import make_executor

        self.node = rclpy.create_node('cell_monitor', namespace=namespace)
        self.executor = make_executor()
        self.bus = None        # composed: the IntraProcessBus of the nodes (see _compose)
        self.interruption: Interruption | None = None   # stop signals held while it spins
        self.executor.add_node(self.node)
        self.messages: dict[str, dict[int, object]] = {t: {} for t in self.TOPICS}
        self.counts = {t: 0 for t in self.TOPICS}
        self.listened = tuple(self.TOPICS)           # the loop topics subscribed to
        self._subscriptions = {}
        self._unfrozen = 0          # messages kept (not bytes) since the last gc.freeze
        self._types = {topic: getattr(importlib.import_module(module), name)
                       for topic, (module, name) in self.TOPICS.items()}
        self._recorder_status = '{}'
        from std_msgs.msg import String

        from dualarm_control.nodes.qos import LATCHED_QOS
        self.node.create_subscription(String, 'recorder/status', self._recorder_callback,
                                      LATCHED_QOS)
        self._plant_status: dict = {}
        self.node.create_subscription(String, 'sim/status', self._plant_status_callback,
                                      LATCHED_QOS)
        from rclpy.qos import DurabilityPolicy

        from dualarm_msgs.msg import LoadEstimate
        # every estimate (its history is the convergence plot) and the simulator's truth
        self.estimates: list = []
        self.truth: list = []
        kept = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(LoadEstimate, 'load_estimate', self.estimates.append,
                                      kept)
        self.node.create_subscription(LoadEstimate, 'sim/load_parameters', self.truth.append,
                                      kept)
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
        for topic in self.listened:
            self._subscriptions[topic] = self.node.create_subscription(
                self._types[topic], topic[1:], lambda data, t=topic: self._keep(t, data), qos,
                raw=raw)

    def _recorder_callback(self, msg) -> None:
        self._recorder_status = msg.data

    def _plant_status_callback(self, msg) -> None:
        self._plant_status = json.loads(msg.data)

    def plant_status(self) -> dict:
        """Return the plant's last /sim/status (empty before the first)."""
        return dict(self._plant_status)

    def recorder_status(self) -> dict:
        """Return the recorder's last word: messages and newest stamp written, per topic.

        The topics by their names in the cell (as ``TOPICS``).
        """
        from dualarm_control.bag import cell_topic

        status = json.loads(self._recorder_status)
        namespace = self.node.get_namespace()
        return {key: {cell_topic(topic, namespace): value
                      for topic, value in status.get(key, {}).items()}
                for key in ('messages', 'newest_stamp_ns')}

    def _keep(self, topic: str, data) -> None:
        """Keep a loop message (CDR bytes or the message) by its stamp, the first of each."""
        self.counts[topic] += 1
        if isinstance(data, bytes):
            sec, nanosec = _CDR_STAMP.unpack_from(data, 4)   # the header's, after the CDR one
            self.messages[topic].setdefault(sec * 1_000_000_000 + nanosec, data)
        else:
            self.messages[topic].setdefault(_stamp(data), data)
            self._unfrozen += 1
            if self._unfrozen >= self.FREEZE_EVERY:
                self._unfrozen = 0
                gc.freeze()

    def narrow(self, topics: tuple[str, ...]) -> None:
        """Stop listening to the loop topics but ``topics`` (the rest: take_from_bag)."""
        for topic in self.listened:
            if topic not in topics:
                self.node.destroy_subscription(self._subscriptions.pop(topic))
        self.listened = tuple(topics)

    def heard_all(self, condition) -> bool:
        """Whether ``condition(kept)`` holds for the kept messages of every listened topic."""
        return all(condition(self.messages[topic]) for topic in self.listened)

    def take_from_bag(self, topic: str, data: bytes) -> None:
        """Keep a message read from the run's bag, on a loop topic not listened to."""
        if topic in self.messages and topic not in self.listened:
            self._keep(topic, data)

    def decoded(self, topic: str) -> dict[int, object]:
        """Return the messages kept of ``topic`` by stamp, the raw ones deserialized in place."""
        from dualarm_control.nodes import cdr

        kept, msg_type = self.messages[topic], self._types[topic]
        for stamp, data in kept.items():
            if isinstance(data, bytes):
                kept[stamp] = cdr.deserialize(data, msg_type)
        return kept

    def spin_while_busy(self, quiet: float = 0.3, limit: float = 5.0) -> None:
        """Spin until no loop message came for ``quiet`` s (at most ``limit`` s)."""
        deadline = time.monotonic() + limit
        total, since = -1, time.monotonic()
        while time.monotonic() < deadline:
            if sum(self.counts.values()) != total:
                total, since = sum(self.counts.values()), time.monotonic()
            elif time.monotonic() - since > quiet:
                return
            self.spin_once(0.02)

    def spin_once(self, timeout: float) -> None:
        """Run what is due: queued intra-process messages (composed), else one DDS callback.

        With messages queued on the bus, they are delivered for DRAIN_BUDGET; if some are
        still queued then (a lockstep chain never ends), whatever DDS has ready is run
        without waiting (services, timers, latched topics), else the next call waits for
        it. Without queued messages the executor waits up to ``timeout`` s for one
        callback. (A spin_once that finds nothing costs ~90 us: once every 1 ms step of a
        composed --realtime run, after the step's messages, it was a tenth of the step.)
        A stop signal meanwhile is raised (KeyboardInterrupt) once it returns: raised inside
        rclpy's C++ (a callback of the executor's into Python), it aborted the starter
        (std::terminate, exit -6, seen once in a CI run of test_run_cell_interrupt).
        """
        with self.interruption.deferred() if self.interruption else contextlib.nullcontext():
            if self.bus is not None and self.bus.pending:
                self.bus.drain(DRAIN_BUDGET)
                if self.bus.pending:
                    self.executor.spin_once(timeout_sec=0.0)
            else:
                self.executor.spin_once(timeout_sec=timeout)

    def spin_until(self, done, timeout: float, what: str, tick=None) -> None:
        """Spin until ``done()``; raise TimeoutError naming ``what`` after ``timeout`` s.

        ``done()`` and ``tick()`` are called at most every CHECK_PERIOD: a spin runs one
        callback, and a step has some 25 of them.
        """
        now = time.monotonic()
        deadline, checked = now + timeout, -math.inf
        while True:
            if now - checked >= CHECK_PERIOD:
                if done():
                    return
                if tick is not None:
                    tick()
                checked = now
            if now > deadline:
                raise TimeoutError(f'timed out after {timeout:g} s waiting for {what}')
            self.spin_once(0.05)
            now = time.monotonic()

    def start_plant(self, timeout: float) -> None:
        """Call /sim/start and wait for its answer."""
        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, 'sim/start')
        self.spin_until(client.service_is_ready, timeout,
                        f"the {self.node.resolve_service_name('sim/start')} service")
        future = client.call_async(Trigger.Request())
        self.spin_until(future.done, timeout, 'the answer of /sim/start')
        if not future.result().success:
            raise RuntimeError(f'/sim/start refused: {future.result().message}')


PROGRESS_LINE_PERIOD = 2.0    # [s] wall time between two progress lines when not a terminal


class _ProgressLines:
    """Progress on a pipe or a file: a line every PROGRESS_LINE_PERIOD with rate and ETA."""

    def __init__(self) -> None:
        self.next = time.monotonic() + PROGRESS_LINE_PERIOD

    def __call__(self, sim: float, duration: float, wall: float, final: bool = False) -> None:
        now = time.monotonic()
        if now < self.next and not final:
            return
        self.next = now + PROGRESS_LINE_PERIOD
        rate = sim / wall if wall > 0 else 0.0
        eta = (duration - sim) / rate if rate > 0 else float('nan')
        print(f'run_cell: {sim:.3f} / {duration:g} s simulated in {wall:.1f} s wall '
              f'(x{rate:.2f} real time), ETA {eta:.0f} s', file=sys.stderr, flush=True)


def _progress(sim: float, duration: float, wall: float) -> None:
    width = 30
    done = min(sim / duration, 1.0) if duration > 0 else 1.0
    bar = '#' * int(done * width) + '-' * (width - int(done * width))
    rate = sim / wall if wall > 0 else 0.0
    sys.stderr.write(f'\r[{bar}] {sim:6.3f} / {duration:g} s sim   x{rate:5.2f} real time')
    sys.stderr.flush()


def run(options: RunOptions) -> dict:
    """Run the cell; return the report (also written, with plots, to options.report).

    A stop signal before the first node is started raises KeyboardInterrupt; after that the
    run is stopped, cleaned up and reported with ``interrupted`` set.
    """
    from dualarm_control.scenario_check import (
        ScenarioError,
        check_values,
        node_parameters,
        scenario_sections,
    )

    interruption = Interruption()
    interruption.install()
    try:
        _check_namespace(options.namespace)
        if options.strategy is not None and options.strategy not in STRATEGIES:
            raise ValueError(f'strategy must be one of {STRATEGIES}, got {options.strategy!r}')
        scenario = scenario_path(options.scenario)
        sections = scenario_sections(scenario)       # every section and key, before a start
        specs = node_parameters()
        problems = [line for node, values in options.parameters.items()
                    for line in check_values(node, values, specs[node], '-p ')]
        if problems:
            raise ScenarioError('\n'.join(problems))
        if options.strategy is None:                 # the scenario's own, else the default
            supervisor = {spec.name: spec.default for spec in specs['compensation_supervisor']}
            supervisor.update(sections.get('compensation_supervisor', {}))
            supervisor.update(options.parameters.get('compensation_supervisor', {}))
            options = dataclasses.replace(options, strategy=supervisor['strategy'])
        plant = {**sections.get('plant_simulator', {}),
                 **options.parameters.get('plant_simulator', {})}
        duration = options.duration if options.duration is not None else float(
            plant.get('duration', 0.0))
        if not duration > 0:
            raise ValueError('the run needs a duration > 0 s (--duration or the scenario)')
        _check_trajectory({**sections.get('leader_position_controller', {}),
                           **options.parameters.get('leader_position_controller', {})},
                          duration)
        period = run_control_period(options, plant)
        options.report.mkdir(parents=True, exist_ok=True)
        lock = DomainLock(options.domain_id, options.namespace)
        if options.progress:
            where = '' if options.namespace == '/' else f', namespace {options.namespace}'
            print(f'run_cell: ROS_DOMAIN_ID={lock.domain_id}{where}, discovery localhost only '
                  f'(to listen in: source scripts/env.sh; export ROS_DOMAIN_ID={lock.domain_id})',
                  file=sys.stderr, flush=True)
        try:
            return _run(options, scenario, duration, period, lock.domain_id, interruption)
        finally:
            lock.release()
    finally:
        interruption.restore()


def _check_namespace(namespace: str) -> None:
    """Refuse a namespace ROS would not take, saying why (rclpy's own check)."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    try:
        validate_namespace(namespace)
    except InvalidNamespaceException as error:
        reason = str(error).splitlines()[0].rstrip(':')
        raise ValueError(f'--namespace {namespace!r}: {reason}') from None


def _check_trajectory(section: Mapping[str, Any], duration: float) -> None:
    """Refuse a run the leader's trajectory cannot make safely (trajectory.check_duration)."""
    from dualarm_control.config import resolve
    from dualarm_control.position_control import LEADER_PARAMETERS
    from dualarm_control.trajectory import check_duration, trajectory_from_parameters

    values = resolve(LEADER_PARAMETERS, {k: v for k, v in section.items()
                                         if k not in ('use_sim_time',)})
    check_duration(trajectory_from_parameters(values), float(values['trajectory_start']),
                   duration)


def run_control_period(options: RunOptions, plant: Mapping) -> float:
    """Return the run's control period [s].

    The option's; else the scenario plant's; else, for five processes in real time,
    REALTIME_PROCESSES_PERIOD (the rate they keep on this machine); else 1 ms.
    """
    if options.control_period is not None:
        return float(options.control_period)
    if 'control_period' in plant:
        return float(plant['control_period'])
    if options.realtime and not options.composed:
        return REALTIME_PROCESSES_PERIOD
    return DEFAULT_CONTROL_PERIOD


def _remaps(options: RunOptions) -> list[str]:
    """Return the remapping arguments that put every node into the cell's namespace.

    ``__ns`` moves the nodes and their relative names (every topic and service of the
    cell); ``/clock`` goes along (its plant's sim time, not another cell's). /diagnostics
    stays the graph's one topic, as diagnostic aggregators expect; each status is named by
    its node's full name.
    """
    if options.namespace == '/':
        return []
    return ['-r', f'__ns:={options.namespace}', '-r', '/clock:=clock']


def _in_namespace(path: Path, options: RunOptions) -> Path:
    """Return a params file whose node sections reach the nodes in the cell's namespace.

    A section ``plant_simulator:`` is for the node /plant_simulator (rcl matches the fully
    qualified name): in /cell1 the copy in the report folder says
    ``/cell1/plant_simulator:``, every other line as it was. In the root namespace: the file.
    """
    if options.namespace == '/':
        return path
    import re

    target = options.report / 'namespaced' / Path(path).name
    target.parent.mkdir(exist_ok=True)
    target.write_text(re.sub(r'^([A-Za-z_][A-Za-z0-9_]*):', rf'{options.namespace}/\1:',
                             Path(path).read_text(), flags=re.MULTILINE))
    return target


def _overrides(options: RunOptions, duration: float, period: float) -> dict[str, list[str]]:
    """Return the parameters the starter sets, by package/node, over the scenario's."""
    clock_mode = 'realtime' if options.realtime else 'lockstep'
    overrides = {
        'dualarm_control/compensation_supervisor': [f'strategy:={options.strategy}'],
        'dualarm_sim/plant_simulator': ['autostart:=false', f'duration:={duration}',
                                        f'clock_mode:={clock_mode}'],
    }
    for package, node in NODES:             # every node runs at the run's one period
        overrides.setdefault(f'{package}/{node}', []).append(f'control_period:={period!r}')
    for node, values in (REALTIME_SETTINGS if options.realtime else LOCKSTEP_WAITS).items():
        overrides.setdefault(node, []).extend(values)
    if options.realtime and not options.composed:
        # the plant also times the supervisor's answers (its /sim/status timing); composed,
        # where they come within the step, the probe's serialization would cost the step
        overrides['dualarm_sim/plant_simulator'].append('timing_probe:=true')
    return overrides


def _describe_run(options: RunOptions, scenario: Path,
                  overrides: Mapping[str, list[str]]) -> Path:
    """Write what the run is (scenario, strategy, each node's resolved parameters) as JSON.

    ``run_parameters.json`` in the report folder: the recorder puts it into the bag
    (bag.BagWriter.add_run), the report takes its ``parameters``.
    """
    from dualarm_control.scenario_check import assignment_values, resolved_parameters

    files = {node: ([share('dualarm_sim', 'config', 'plant_simulator.yaml')]
                    if node == 'plant_simulator' else []) + [scenario] for _, node in NODES}
    starter = {key.split('/')[-1]: assignment_values(values) for key, values in
               overrides.items()}
    for node, values in options.extra.items():
        starter.setdefault(node, {}).update(assignment_values(values))
    run = {'scenario': str(scenario), 'strategy': options.strategy,
           'clock_mode': 'realtime' if options.realtime else 'lockstep',
           'namespace': options.namespace,
           'parameters': resolved_parameters(files, options.parameters, starter)}
    path = options.report / 'run_parameters.json'
    path.write_text(json.dumps({'run': run, 'scenario_text': Path(scenario).read_text()},
                               indent=1) + '\n')
    return path


def _parameters_file(options: RunOptions) -> Path | None:
    """Write the -p parameters as a parameters file in the report folder (None: none)."""
    if not options.parameters:
        return None
    import yaml

    path = options.report / 'parameters.yaml'
    path.write_text(yaml.safe_dump({node: {'ros__parameters': values}
                                    for node, values in options.parameters.items()}))
    return path


def _run(options: RunOptions, scenario: Path, duration: float, period: float,
         domain_id: int, interruption: Interruption) -> dict:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from dualarm_control.nodes.runner import freeze_heap

    steps = int(round(duration / period))
    env = _environment(domain_id)
    overrides = _overrides(options, duration, period)
    given = _parameters_file(options)              # -p NODE.NAME:=VALUE, after the scenario
    described = _describe_run(options, scenario, overrides)   # into the bag and the report
    # the params files as the nodes read them: in a namespace, addressed to its nodes
    plant_defaults = _in_namespace(share('dualarm_sim', 'config', 'plant_simulator.yaml'),
                                   options)
    scenario_file = _in_namespace(scenario, options)
    given = _in_namespace(given, options) if given is not None else None
    processes: list[tuple[str, subprocess.Popen]] = []
    in_process: list = []
    use_dds_environment(env)
    args = None
    if options.composed:
        # one process: the params files and overrides go to every node of the context;
        # each node picks its own section and the parameters it declares
        args = ['--ros-args', '--params-file', str(plant_defaults),
                '--params-file', str(scenario_file)] + (
                    ['--params-file', str(given)] if given else []) + _remaps(options)
        for override in sum(overrides.values(), []):
            args += ['-p', override]
    # the stop signals are this starter's (Interruption), not rclpy's: the context stays up
    # for the clean-up
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    # a run that records in separate processes: once started the monitor hears the tracking
    # (its progress, and the lockstep's last step), the rest comes from the bag
    from_bag = options.bag is not None and not options.composed
    prioritized = options.realtime and options.priorities and not options.composed
    monitor = Monitor(depth=2 * steps + 100, raw=not options.composed,
                      namespace=options.namespace)
    monitor.interruption = interruption
    wall_start = time.monotonic()
    failure = None
    recorder = None
    sim_wall = 0.0
    usage: dict[str, dict[str, float]] = {}    # each node process's peak RSS and CPU time
    scheduled: dict[str, str] = {}             # realtime: each process's priority class
    try:
        if options.composed:
            in_process = _compose(monitor, options.bag, described)
        if options.bag is not None and not options.composed:
            args = [str(INSTALL / 'dualarm_control' / 'lib' / 'dualarm_control' /
                        'bag_recorder'), '--ros-args', '-p', f'path:={options.bag}',
                    '-p', f'run_file:={described}'] + _remaps(options)
            with interruption.deferred():
                log = open(options.report / 'bag_recorder.log', 'w')
                recorder = subprocess.Popen(
                    args, env=env, stdout=log, stderr=subprocess.STDOUT,
                    preexec_fn=scheduling.preexec('bag_recorder') if prioritized else None)
        if options.live is not None:      # an observer (live_view.py): nice 10 in any mode
            with interruption.deferred():
                log = open(options.report / 'live_view.log', 'w')
                processes.append(('live_view', subprocess.Popen(
                    [str(INSTALL / 'dualarm_control' / 'lib' / 'dualarm_control' / 'live_view'),
                     '--ros-args', '-p', f'port:={options.live}', *_remaps(options)],
                    env=env, stdout=log,
                    stderr=subprocess.STDOUT, preexec_fn=scheduling.preexec('live_view'))))
        for package, node in NODES if not options.composed else ():
            files = [plant_defaults] if node == 'plant_simulator' else []
            files.append(scenario_file)
            if given is not None and node in options.parameters:
                files.append(given)
            args = [str(INSTALL / package / 'lib' / package / node), '--ros-args',
                    *_remaps(options)]
            for path in files:
                args += ['--params-file', str(path)]
            for override in overrides.get(f'{package}/{node}', []) + options.extra.get(
                    node, []):
                args += ['-p', override]
            with interruption.deferred():
                log = open(options.report / f'{node}.log', 'w')
                processes.append((node, subprocess.Popen(
                    args, env=env, stdout=log, stderr=subprocess.STDOUT,
                    preexec_fn=scheduling.preexec(node) if prioritized else None)))

        def died():
            dead = [name for name, p in processes if p.poll() is not None]
            if recorder is not None and recorder.poll() is not None:
                dead.append('bag_recorder')
            return dead

        def recording_everything():
            if options.bag is None:
                return True
            counts = monitor.recorder_status()['messages']
            return all(counts.get(topic, 0) > 0 for topic in monitor.TOPICS)

        def recorded_to_the_end():
            if options.bag is None or died():
                return True
            newest = monitor.recorder_status()['newest_stamp_ns']
            return all(newest.get(topic, -1) >= target[topic] for topic in target)

        monitor.spin_until(lambda: monitor.heard_all(bool) and monitor.estimates
                           and recording_everything() or died(), 60.0,
                           'every node (a first message on each loop topic and an estimate, '
                           'recorded)')
        if died():
            raise RuntimeError(f'nodes died at start: {died()} (see their logs in '
                               f'{options.report})')
        if prioritized:
            scheduled = {name: scheduling.applied(p.pid) for name, p in processes}
            if recorder is not None:
                scheduled['bag_recorder'] = scheduling.applied(recorder.pid)
        freeze_heap()
        monitor.start_plant(30.0)
        if from_bag:
            monitor.narrow(('/leader/tracking',))
        sim_start = time.monotonic()
        last = (steps - 1) * to_nanoseconds(period)
        tracking = monitor.messages['/leader/tracking']

        lines = None if sys.stderr.isatty() else _ProgressLines()

        def tick(final=False):
            if options.progress:
                newest = max(tracking) * 1e-9 if tracking else 0.0
                if lines is None:
                    _progress(newest, duration, time.monotonic() - sim_start)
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
        if options.progress:
            tick(final=True)
            if lines is None:
                sys.stderr.write('\n')
        target = _recording_target(monitor, options.realtime, last, to_nanoseconds(period))
        monitor.spin_until(recorded_to_the_end, 10.0, 'the recorder to write the last step')
        if died():
            failure = f'nodes died during the run: {died()}'
    except KeyboardInterrupt:
        failure = f'interrupted by {interruption.received or "SIGINT"}'
        sim_wall = time.monotonic() - wall_start
    except (TimeoutError, RuntimeError, ValueError) as error:
        failure = str(error)
        sim_wall = time.monotonic() - wall_start
    finally:
        # from here on signals are only noted; a second one hurries the clean-up (SIGKILL)
        interruption.hold()
        # a terminal's Ctrl-C (or a kill of the process group) reached every node too
        grace_until = time.monotonic() + STOP_GRACE if interruption.received else None
        exits: dict[str, int] = {}
        try:
            exits.update(_stop(processes, interruption, grace_until, usage))
            _drain(monitor, in_process)
            for node in in_process:                  # the recorder is the last of them
                on_shutdown = getattr(node, 'on_shutdown', None)
                if on_shutdown is not None:
                    on_shutdown()
                name = node.get_name()
                monitor.executor.remove_node(node)
                node.destroy_node()
                exits[name] = 0
        finally:
            if recorder is not None:             # last, so it keeps the final messages
                exits.update(_stop([('bag_recorder', recorder)], interruption,
                                   grace_until, usage))
            monitor.node.destroy_node()
            rclpy.try_shutdown()
    bad_exits = {name: code for name, code in exits.items() if code != 0}
    if bad_exits and failure is None:
        failure = f'nodes exited with errors: {bad_exits}'
    recorded = None
    from dualarm_control.bag import bag_layout, read_messages

    if options.bag is not None and bag_layout(options.bag).is_file():

        recorded = {}
        for topic, _, data, *_ in read_messages(options.bag, options.namespace):
            recorded[topic] = recorded.get(topic, 0) + 1
            monitor.take_from_bag(topic, data)
    if options.composed:
        usage['composed'] = _process_usage('self')
    report = _report(options, scenario, monitor, steps, period, sim_wall,
                     time.monotonic() - wall_start, exits, failure, recorded,
                     interruption.received, usage, scheduled)
    _plots(monitor, options.report, steps,
           f"{Path(scenario).stem}, strategy {options.strategy}, "
           f"{'realtime' if options.realtime else 'lockstep'}")
    return report


def _recording_target(monitor: Monitor, realtime: bool, last: int,
                      period_ns: int) -> dict[str, int]:
    """Return, per loop topic, the newest stamp the recorder must have written at the end.

    Lockstep to its last step: every topic's last step. Otherwise (realtime, or a
    protective stop that ended the run early): what the monitor heard of the topics it
    listens to, and the plant's last state on the plant's own topics.
    """
    status = monitor.plant_status()
    if not realtime and not status.get('protective_stop'):
        return dict.fromkeys(monitor.TOPICS, last)
    target = {topic: max(monitor.messages[topic]) for topic in monitor.listened
              if monitor.messages[topic]}
    final = int(status.get('step', 0)) * period_ns
    for topic in ('/leader/joint_states', '/follower/joint_states', '/leader/wrench',
                  '/follower/wrench'):
        target[topic] = max(target.get(topic, 0), final)
    return target


def _compose(monitor: Monitor, bag: Path | None, described: Path) -> list:
    """Create every node in this process, on the monitor's executor (recorder last).

    The topics between them (and the monitor) go over an IntraProcessBus, not DDS.
    """
    import rclpy

    from dualarm_control.nodes import cdr
    from dualarm_control.nodes.compensation_supervisor import CompensationSupervisor
    from dualarm_control.nodes.follower_force_controller import FollowerForceController
    from dualarm_control.nodes.intra_process import IntraProcessBus
    from dualarm_control.nodes.leader_position_controller import LeaderPositionController
    from dualarm_control.nodes.load_estimator import LoadEstimatorNode
    from dualarm_sim.nodes.plant_simulator import PlantSimulator

    nodes = [LeaderPositionController(), FollowerForceController(), CompensationSupervisor(),
             LoadEstimatorNode(), PlantSimulator()]
    if bag is not None:
        from dualarm_control.nodes.bag_recorder import BagRecorder

        nodes.append(BagRecorder(parameter_overrides=[
            rclpy.parameter.Parameter('path', rclpy.Parameter.Type.STRING, str(bag)),
            rclpy.parameter.Parameter('run_file', rclpy.Parameter.Type.STRING,
                                      str(described))]))
    for node in nodes:
        cdr.install(node)       # what stays on DDS (readers in other processes, latched)
    monitor.bus = IntraProcessBus()
    monitor.bus.take_over([monitor.node] + nodes)
    for node in nodes:
        monitor.executor.add_node(node)
    return nodes


def _drain(monitor: Monitor, nodes: list, quiet: float = 0.2, limit: float = 2.0) -> None:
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


def _process_usage(pid) -> dict[str, float]:
    """Return a process's memory [MB] and CPU time [s] so far (empty when it is gone).

    ``pid``: a process id or 'self'. ``rss_mb``: the peak resident set (VmHWM), which counts
    in full the pages of shared libraries every node maps (pinocchio's, rclpy's, numpy's:
    some 90 MB); ``pss_mb``: the proportional set now, those pages divided among the
    processes that share them: what the node adds to the machine's memory.
    """
    try:
        status = Path(f'/proc/{pid}/status').read_text()
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        rollup = Path(f'/proc/{pid}/smaps_rollup').read_text()
    except OSError:
        return {}

    def kilobytes(text: str, key: str) -> int:
        return next((int(line.split()[1]) for line in text.splitlines()
                     if line.startswith(key)), 0)

    ticks = os.sysconf('SC_CLK_TCK')
    return {'rss_mb': kilobytes(status, 'VmHWM:') / 1024.0,
            'pss_mb': kilobytes(rollup, 'Pss:') / 1024.0,
            'cpu_s': (int(fields[11]) + int(fields[12])) / ticks}    # utime + stime


def _stop(processes, interruption: Interruption | None = None,
          grace_until: float | None = None,
          usage: dict[str, dict[str, float]] | None = None) -> dict[str, int]:
    """SIGINT every process, as Ctrl-C would; SIGKILL what is still there after STOP_TIMEOUT.

    Until ``grace_until`` (monotonic time) the processes are first given the chance to end
    on their own: a terminal's Ctrl-C reached them already, and a second SIGINT would cut
    their own shutdown short (the recorder's closing of its bag). A second stop signal noted
    by ``interruption`` (a second Ctrl-C) kills at once; a first one that comes while the
    processes stop (a run that ended as a Ctrl-C came) only joins the stop: killed at once,
    the nodes that stopped cleanly were reported failed. Just before its SIGINT,
    each process's peak memory and CPU time go into ``usage`` (by name).
    """
    def hurry() -> bool:
        return interruption is not None and interruption.count > 1

    def wait(process, until: float) -> None:
        while process.poll() is None and time.monotonic() < until and not hurry():
            try:
                process.wait(timeout=0.05)
            except subprocess.TimeoutExpired:
                pass

    for _, process in processes:
        wait(process, grace_until or 0.0)
    for name, process in processes:
        if process.poll() is None:
            if usage is not None:
                usage[name] = _process_usage(process.pid)
            process.send_signal(signal.SIGINT)
    deadline = time.monotonic() + STOP_TIMEOUT
    exits = {}
    for name, process in processes:
        wait(process, deadline)
        if process.poll() is None and not hurry():
            # hung: its threads' stacks to its log first (runner.HANG_SIGNAL; seen about
            # once in 200 stops, with nothing in the log to say where it hung)
            process.send_signal(HANG_SIGNAL)
            wait(process, time.monotonic() + HANG_DUMP_WAIT)
        if process.poll() is None:
            process.kill()
        exits[name] = process.wait()
    return exits


def _series(monitor: Monitor, topic: str, steps: int) -> list:
    messages = monitor.decoded(topic)
    return [messages[s] for s in sorted(messages)][:steps]


def _report(options, scenario, monitor, steps, period, sim_wall, wall, exits, failure,
            recorded, interrupted, usage, scheduled) -> dict:
    tracking = _series(monitor, '/leader/tracking', steps)
    status = _series(monitor, '/compensation/status', steps)
    plant = monitor.plant_status()
    stop = plant.get('protective_stop')
    if stop:          # the figures are the cell's up to its protective stop
        end = int(stop['step']) * to_nanoseconds(period)
        tracking = [m for m in tracking if _stamp(m) < end]
        status = [m for m in status if _stamp(m) < end]
    ratio = max((float(np.max(np.abs(m.torque_required) / m.torque_limit))
                 for m in tracking), default=float('nan'))
    eps_max = max((m.position_error_norm for m in tracking), default=float('nan'))
    delta = tracking[0].position_error_bound if tracking else float('nan')
    counters = plant.get('counters', {})
    verdict = run_verdict(
        eps_max, delta, ratio,
        {role: int(counters.get(f'{role}_at_limit', 0)) for role in ('leader', 'follower')},
        stop, failure or (None if tracking else 'no step was answered'),
        period * sum(m.position_error_norm > delta * (1.0 + DELTA_TOLERANCE)
                     for m in tracking))
    report = {
        'scenario': str(scenario),
        'strategy': options.strategy,
        'clock_mode': 'realtime' if options.realtime else 'lockstep',
        'namespace': options.namespace,
        'ok': failure is None,
        'failure': failure,
        # within_bounds | degraded | protective_stop | failed, and what it rests on
        # (dualarm_control/verdict.py); run_cell.py exits with its code
        'verdict': verdict,
        'interrupted': interrupted,          # the stop signal's name, or None
        'control_period_s': period,
        'steps': len(tracking),
        'sim_time_s': len(tracking) * period,
        'wall_time_s': wall,
        'real_time_factor': len(tracking) * period / sim_wall if sim_wall > 0 else 0.0,
        'leader_torque_over_limit_max': ratio,
        'leader_steps_at_torque_limit': sum(any(m.joint_at_torque_limit) for m in tracking),
        'leader_position_error_max_m': eps_max,
        'delta_m': delta,
        'compensation_active_s': sum(m.compensation_active for m in status) * period,
        **_estimate_report(monitor),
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
        # realtime: what each process ran with (nodes/scheduling.py: 'rr 20', 'nice 10')
        'scheduling': scheduled,
        'realtime': (_realtime_report(monitor.plant_status(), period) if options.realtime
                     else None),
        # every node's parameters as it ran with them (defaults, files, -p, the starter's)
        'parameters': _described_parameters(options.report),
    }
    options.report.mkdir(parents=True, exist_ok=True)
    (options.report / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
    return report


def _described_parameters(folder: Path) -> dict | None:
    path = folder / 'run_parameters.json'
    return json.loads(path.read_text())['run']['parameters'] if path.is_file() else None


def _realtime_report(status: dict, control_period: float) -> dict | None:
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
        'rejected': {role: int(counters[f'{role}_rejected']) for role in roles},
    }


def _reported_status() -> dict[int, str]:
    from dualarm_control.estimation.estimate_status import STATUS_NAMES

    return {**STATUS_NAMES, 5: 'ground_truth'}     # LoadEstimate.STATUS_GROUND_TRUTH


REPORTED_STATUS = _reported_status()


def _estimate_report(monitor: Monitor) -> dict:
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


def _plots(monitor: Monitor, folder: Path, steps: int, heading: str) -> None:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    tracking = _series(monitor, '/leader/tracking', steps)
    if not tracking:
        return
    t = np.array([_stamp(m) for m in tracking]) * 1e-9
    required = np.array([m.torque_required for m in tracking])
    limits = np.array(tracking[0].torque_limit)
    fig, axes = plt.subplots(3, 2, figsize=(12, 11))
    for j in range(required.shape[1]):
        axes[0, 0].plot(t, required[:, j] / limits[j], label=f'joint {j + 1}')
    axes[0, 0].axhline(1.0, color='k', linestyle='--', linewidth=0.8)
    axes[0, 0].axhline(-1.0, color='k', linestyle='--', linewidth=0.8)
    axes[0, 0].set(title='leader torque required / limit', xlabel='time [s]', ylabel='[1]')
    axes[0, 0].legend(fontsize=7, ncol=3)
    eps = np.array([m.position_error_norm for m in tracking])
    axes[0, 1].plot(t, eps * 1e3, label='eps')
    axes[0, 1].axhline(tracking[0].position_error_bound * 1e3, color='k', linestyle='--',
                       label='delta')
    axes[0, 1].set(title='leader position error (Eq. 24)', xlabel='time [s]', ylabel='mm')
    axes[0, 1].legend(fontsize=7)
    for ax, topic, title in ((axes[1, 0], '/leader/wrench', 'leader sensor force'),
                             (axes[1, 1], '/follower/compensation_wrench',
                              'compensating wrench (force, world)')):
        series = _series(monitor, topic, steps)
        if series:
            ts = np.array([_stamp(m) for m in series]) * 1e-9
            force = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]
                              for m in series])
            for k, axis in enumerate('xyz'):
                ax.plot(ts, force[:, k], label=f'f{axis}')
        ax.set(title=title, xlabel='time [s]', ylabel='N')
        ax.legend(fontsize=7)
    follower = _series(monitor, '/follower/wrench', steps)
    if follower:
        ts = np.array([_stamp(m) for m in follower]) * 1e-9
        force = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]
                          for m in follower])
        for k, axis in enumerate('xyz'):
            axes[1, 0].plot(ts, force[:, k], linestyle=':', label=f'follower f{axis}')
        axes[1, 0].set_title('sensor forces: leader (solid), follower (dotted)')
        axes[1, 0].legend(fontsize=6, ncol=2)
    _plot_estimate(monitor, axes[2])
    _mark_events(monitor, steps, axes.ravel())
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    fig.suptitle(heading)
    fig.tight_layout()
    fig.savefig(folder / 'run.png', dpi=100)
    plt.close(fig)


def _mark_events(monitor: Monitor, steps: int, axes) -> None:
    """Shade where compensation was active; a line where the estimate first converged."""
    status = _series(monitor, '/compensation/status', steps)
    spans, start = [], None
    for message in status:
        t = _stamp(message) * 1e-9
        if message.compensation_active and start is None:
            start = t
        elif not message.compensation_active and start is not None:
            spans.append((start, t))
            start = None
    if start is not None:
        spans.append((start, _stamp(status[-1]) * 1e-9))
    converged = next((_stamp(m) * 1e-9 for m in monitor.estimates if m.status == 1), None)
    for ax in axes:
        for index, (begin, end) in enumerate(spans):
            ax.axvspan(begin, end, color='tab:orange', alpha=0.12,
                       label='compensation active' if index == 0 else None)
        if converged is not None:
            ax.axvline(converged, color='tab:green', linestyle='-.', linewidth=1.0,
                       label='estimate converged')
    if spans or converged is not None:
        axes[1].legend(fontsize=7)


def _plot_estimate(monitor: Monitor, axes) -> None:
    """Mass and centre of mass of the estimate with +-1 std bands, against the truth."""
    from dualarm_control.estimation.uncertainty import standard_deviations

    estimates = [m for m in monitor.estimates if m.sample_count > 0 and m.mass > 0]
    truth = monitor.truth[-1] if monitor.truth else None
    axes[0].set(title='load mass estimate +- 1 std', xlabel='time [s]', ylabel='kg')
    axes[1].set(title='centre of mass estimate +- 1 std (follower sensor frame)',
                xlabel='time [s]', ylabel='m')
    if not estimates:
        return
    t = np.array([_stamp(m) for m in estimates]) * 1e-9
    std = np.array([standard_deviations(np.reshape(m.parameter_covariance, (10, 10)))
                    for m in estimates])
    mass = np.array([m.mass for m in estimates])
    axes[0].plot(t, mass, label='estimate')
    axes[0].fill_between(t, mass - std[:, 0], mass + std[:, 0], alpha=0.3)
    com = np.array([[m.center_of_mass.x, m.center_of_mass.y, m.center_of_mass.z]
                    for m in estimates])
    for k, axis in enumerate('xyz'):
        spread = std[:, 1 + k] / mass
        axes[1].plot(t, com[:, k], label=f'c{axis}')
        axes[1].fill_between(t, com[:, k] - spread, com[:, k] + spread, alpha=0.3)
    if truth is not None:
        axes[0].axhline(truth.mass, color='k', linestyle='--', label='true')
        for value in (truth.center_of_mass.x, truth.center_of_mass.y, truth.center_of_mass.z):
            axes[1].axhline(value, color='k', linestyle='--', linewidth=0.8)
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=7)
