"""Across machines: the graph split over two hosts joined by a cable that delays and loses.

Three network namespaces: host A runs plant_simulator; host B runs the four other nodes and
this test's listener (two_hosts_probe.py); the third holds the cable between them
(two_hosts_wire.py, on one end of each host's veth pair), through which every frame passes
with the delay and loss it is told. This kernel has no sch_netem, so ``tc qdisc ... netem``
is not available: the cable does netem's work in userspace. DDS finds the other host by
multicast over the cable (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET; the namespaces reach
nothing but each other) on a private ROS_DOMAIN_ID, with FASTDDS_BUILTIN_TRANSPORTS=UDPv4
(no shared memory, as on one machine). Every message between the hosts crosses the cable:
the cable's counters show it, and so does the step rate under delay.

The paper's scenario (scenarios/paper_section4.yaml), in lockstep as the starter runs it,
goes through five phases:

1. a clean cable, 1 s of sim time: every step answered, the leader within 0.2 mm;
2. 20 ms each way, 5 % of the frames lost (each way): slower, no drive holds;
3. 100 ms each way, 25 % lost: slower still, the plant resends states;
4. the cable pulled (every frame lost) for 3.5 s: the plant's drives hold and it says so;
5. a clean cable again: the graph resumes, every node says OK again.

Over the whole run every applied torque stays within its joint's limit, no message holds a
NaN, the grasp wrenches stay bounded, and every node exits 0. The main test runs with
scripts/fastdds_lossy_link.xml (a 20 ms heartbeat: a lost sample is repaired within a few
round trips); the second runs 300 clean steps and phase 2 with Fast DDS's defaults (a 3 s
heartbeat: a lost sample waits for it, and a drive may hold meanwhile). Each prints the
figures of its phases: steps per second, the plant's counters, what /diagnostics and the
logs said, what crossed the cable.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
import json
import math
import os
from pathlib import Path
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from ros_graph import ROOT, executable, graph_environment, private_domain, share

from dualarm_control.arm_description import load_arm
from dualarm_sim.scenario_check import node_section

HERE = Path(__file__).resolve().parent
SCENARIO = share('dualarm_control', 'scenarios', 'paper_section4.yaml')
PLANT_DEFAULTS = share('dualarm_sim', 'config', 'plant_simulator.yaml')
LOSSY_LINK_PROFILE = ROOT / 'scripts' / 'fastdds_lossy_link.xml'
HOST_A_NODES = {   # name -> (package, params files, overrides): the starter's lockstep
    'plant_simulator': ('dualarm_sim', [PLANT_DEFAULTS, SCENARIO], ['autostart:=false']),
}
HOST_B_NODES = {
    'leader_position_controller': ('dualarm_control', [SCENARIO],
                                   ['wait_for_feedforward:=true']),
    'follower_force_controller': ('dualarm_control', [SCENARIO],
                                  ['wait_for_compensation:=true']),
    'compensation_supervisor': ('dualarm_control', [SCENARIO], []),
    'load_estimator': ('dualarm_control', [SCENARIO], []),
}
STEP_NS = 1_000_000            # the scenario's dt
LOCKSTEP_TIMEOUT = 2.0         # [s] plant_simulator.yaml: a silent arm's drives hold


@dataclass(frozen=True)
class Phase:
    """One stretch of the run: the cable's setting, and how long it lasts."""

    name: str
    delay: float                  # [s] each way
    loss: float                   # [1] each way, per frame
    seconds: float | None = None  # [s] of wall time, or
    steps: int | None = None      # until this many more steps


CLEAN = Phase('clean', 0.0, 0.0, steps=1000)                 # 1 s of sim time
PHASES = (
    CLEAN,
    Phase('delay 20 ms, loss 5 %', 0.020, 0.05, seconds=8.0),
    Phase('delay 100 ms, loss 25 %', 0.100, 0.25, seconds=8.0),
    Phase('cable pulled', 0.0, 1.0, seconds=3.5),
    Phase('cable back', 0.0, 0.0, steps=300),
)
TAIL = 1.5    # [s] run on after the last phase, for every node's /diagnostics of it


def _cannot_run() -> str | None:
    """Return why this machine cannot run the test, or None."""
    if os.geteuid() != 0:
        return 'needs root: it creates network namespaces and veth pairs'
    if shutil.which('ip') is None:
        return "needs iproute2's ip (network namespaces, veth)"
    probe = f'dualarm-check-{os.getpid()}'
    result = subprocess.run(['ip', 'netns', 'add', probe], capture_output=True, text=True)
    if result.returncode != 0:
        return f'ip netns add failed: {result.stderr.strip()}'
    subprocess.run(['ip', 'netns', 'del', probe], capture_output=True)
    return None


def _ip(*args: str) -> None:
    result = subprocess.run(['ip', *args], capture_output=True, text=True)
    assert result.returncode == 0, f'ip {" ".join(args)}: {result.stderr}'


@contextlib.contextmanager
def two_hosts():
    """Create hosts A and B (eth0 at 10.213.x.1 and .2/24) and the cable's namespace.

    Yields (host A, host B, cable namespace, the cable's two ports); all removed after.
    """
    tag = os.getpid()
    hosts = (f'dualarm-{tag}-a', f'dualarm-{tag}-b')
    cable = f'dualarm-{tag}-cable'
    ports = (f'ca{tag}', f'cb{tag}')          # interface names: 15 characters at most
    subnet = f'10.213.{tag % 250}'
    made = []
    try:
        for name in (*hosts, cable):
            # one left by a killed run of a process that had this pid: ours by its name
            subprocess.run(['ip', 'netns', 'del', name], capture_output=True)
            _ip('netns', 'add', name)
            made.append(name)
            _ip('-n', name, 'link', 'set', 'lo', 'up')
        for host, port, address in zip(hosts, ports, ('1', '2'), strict=True):
            _ip('link', 'add', 'eth0', 'netns', host, 'type', 'veth', 'peer', 'name', port,
                'netns', cable)
            _ip('-n', host, 'addr', 'add', f'{subnet}.{address}/24', 'dev', 'eth0')
            _ip('-n', host, 'link', 'set', 'eth0', 'up')
            _ip('-n', cable, 'link', 'set', port, 'up', 'promisc', 'on')
        yield hosts[0], hosts[1], cable, ports
    finally:
        for name in made:       # a namespace's veth ends, and so the pairs, go with it
            subprocess.run(['ip', 'netns', 'del', name], capture_output=True)


class Talker:
    """A helper process in a namespace that answers commands line by line."""

    def __init__(self, namespace: str, args: list[str], env: dict[str, str]) -> None:
        """Start ``args`` in ``namespace``."""
        self.process = subprocess.Popen(['ip', 'netns', 'exec', namespace, *args], env=env,
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT, text=True, bufsize=1)
        self.lines: queue.Queue[str] = queue.Queue()
        self.progress: dict = {}              # the newest 'progress {...}' line
        self.output: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.process.stdout:
            if line.startswith('progress '):
                self.progress = json.loads(line.split(' ', 1)[1])
                continue
            self.output.append(line)
            self.lines.put(line.strip())

    def expect(self, prefix: str, timeout: float, what: str, context=None) -> str:
        """Return the next line that starts with ``prefix``; fail after ``timeout`` s.

        ``context()``, if given, says more in the failure.
        """
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self.lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                more = context() if context is not None else ''
                pytest.fail(f'timed out after {timeout} s waiting for {what}: {more}')
            if line.startswith(prefix):
                return line

    def ask(self, command: str, answer: str, timeout: float = 5.0) -> str:
        """Send ``command``; return its answer, the next line starting with ``answer``."""
        self.process.stdin.write(command + '\n')
        self.process.stdin.flush()
        return self.expect(answer, timeout, f'the answer to {command!r}')


def _start_node(namespace: str, package: str, node: str, files, overrides, env,
                log: Path) -> subprocess.Popen:
    """Start a node in a namespace as `ros2 run package node --ros-args ...` would."""
    args = ['ip', 'netns', 'exec', namespace, str(executable(package, node)), '--ros-args']
    for path in files:
        args += ['--params-file', str(path)]
    for override in overrides:
        args += ['-p', override]
    with open(log, 'w') as handle:
        return subprocess.Popen(args, env=env, stdout=handle, stderr=subprocess.STDOUT)


def _stop(process: subprocess.Popen, timeout: float = 10.0) -> int:
    """SIGINT a process (`ip netns exec` execs the node: the pid is the node's)."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    try:
        return process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        return process.wait()


@dataclass
class Run:
    """What a run left: the probe's records, the phases' times, the cable, the logs."""

    records: dict
    marks: dict          # phase name -> (monotonic from, to, wall clock from, to)
    cable: dict          # phase name -> the cable's counters at its start and end
    logs: dict           # node -> its output
    exits: dict          # process -> exit code
    stopped: float       # wall clock when the nodes were told to stop


def run_across(env: dict[str, str], folder: Path, phases) -> Run:
    """Run the paper's scenario across two hosts through ``phases`` of the cable."""
    processes: dict[str, subprocess.Popen] = {}
    wire = probe = None
    marks, cable_stats, exits = {}, {}, {}
    stopped = math.inf
    with two_hosts() as (host_a, host_b, cable, ports):
        try:
            wire = Talker(cable, [sys.executable, str(HERE / 'two_hosts_wire.py'), *ports],
                          env)
            wire.expect('ready', 10.0, 'the cable')
            for host, nodes in ((host_a, HOST_A_NODES), (host_b, HOST_B_NODES)):
                for name, (package, files, overrides) in nodes.items():
                    processes[name] = _start_node(host, package, name, files, overrides, env,
                                                  folder / f'{name}.log')
            probe = Talker(host_b, [sys.executable, str(HERE / 'two_hosts_probe.py'),
                                    str(folder / 'probe.json')], env)

            def alive() -> None:
                dead = {n: p.returncode for n, p in processes.items() if p.poll() is not None}
                assert not dead, (dead, _logs(folder))

            probe.expect('ready', 90.0, 'a first message on every loop topic, across hosts',
                         lambda: (probe.progress, wire.ask('stats', 'stats'), _logs(folder)))
            alive()
            probe.ask('start', 'started', 30.0)          # /sim/start, from host B

            def step() -> int:
                return probe.progress.get('step', -1)

            for phase in phases:
                at_start = json.loads(wire.ask(f'both {phase.delay} {phase.loss}', 'ok')
                                      .split(' ', 1)[1])
                begin, begin_wall = time.monotonic(), time.time()
                if phase.seconds is not None:
                    while time.monotonic() < begin + phase.seconds:
                        alive()
                        time.sleep(0.05)
                else:
                    target = max(step(), 0) + phase.steps
                    while step() < target:
                        alive()
                        assert time.monotonic() < begin + 90.0, \
                            f'{phase.name}: stuck at step {step()} (target {target})'
                        time.sleep(0.05)
                marks[phase.name] = (begin, time.monotonic(), begin_wall, time.time())
                cable_stats[phase.name] = (at_start, json.loads(
                    wire.ask('stats', 'stats').split(' ', 1)[1]))
            time.sleep(TAIL)
            alive()
        finally:
            stopped = time.time()
            exits = {name: _stop(process) for name, process in processes.items()}
            if probe is not None:
                exits['probe'] = _stop(probe.process)
            if wire is not None:
                wire.process.stdin.close()          # it ends at the end of its input
                exits['wire'] = wire.process.wait(timeout=10.0)
    logs = {name: (folder / f'{name}.log').read_text() for name in processes}
    logs['probe'] = ''.join(probe.output)
    logs['wire'] = ''.join(wire.output)
    records = json.loads((folder / 'probe.json').read_text())
    return Run(records, marks, cable_stats, logs, exits, stopped)


def _logs(folder: Path) -> dict[str, str]:
    return {p.stem: p.read_text()[-2000:] for p in folder.glob('*.log')}


LOG_LINE = re.compile(r'^\[(WARN|ERROR)\] \[(\d+\.\d+)\] \[(\w+)\]: (.*)$')


def figures(run: Run) -> dict:
    """Return each phase's figures: rate, error, counters, diagnostics, logs, cable."""
    first_seen: dict[int, float] = {}
    for received, stamp, *_ in run.records['/leader/joint_states']:
        first_seen.setdefault(stamp, received)
    diagnostics = run.records['/diagnostics']
    plant = [r for r in diagnostics if r[2] == 'plant_simulator']
    log_lines = [(float(m[2]), m[3], m[1], re.sub(r'\d+\.\d+', '#', m[4]))
                 for text in run.logs.values() for m in map(LOG_LINE.match, text.splitlines())
                 if m]
    result = {}
    for name, (begin, end, begin_wall, end_wall) in run.marks.items():
        stamps = sorted(s for s, t in first_seen.items() if begin <= t < end)
        tracking = [r for r in run.records['/leader/tracking']
                    if stamps and stamps[0] <= r[1] <= stamps[-1]]
        # the plant's counters before and just after the phase (/diagnostics: once a second)
        start = next((r[5] for r in reversed(plant) if r[1] < begin_wall), {})
        after = next((r[5] for r in plant if r[1] >= end_wall), plant[-1][5] if plant else {})
        not_ok: dict[str, set] = {}
        for _, sent, node, level, message, _ in diagnostics:
            if begin_wall <= sent < end_wall and level:
                not_ok.setdefault(node, set()).add(f"{'WARN' if level == 1 else 'ERROR'}: "
                                                   f'{message}')
        logged: dict[str, dict[str, int]] = {}
        for when, node, level, text in log_lines:
            if begin_wall <= when < end_wall:
                lines = logged.setdefault(node, {})
                lines[f'{level}: {text}'] = lines.get(f'{level}: {text}', 0) + 1
        before, cable = run.cable[name]
        result[name] = {
            'wall_s': round(end - begin, 2),
            'steps': len(stamps),
            'steps_per_s': round(len(stamps) / (end - begin), 1),
            'step_range': [stamps[0] // STEP_NS, stamps[-1] // STEP_NS] if stamps else None,
            'eps_max_mm': round(max(r[2] for r in tracking) * 1e3, 4) if tracking else None,
            'plant_counters_before': _counters(start),
            'plant_counters_after': _counters(after),
            'diagnostics_not_ok': {node: sorted(v) for node, v in not_ok.items()},
            'logged': logged,
            'cable_frames': {d: cable[d]['frames'] - before[d]['frames'] for d in cable},
            'cable_lost': {d: cable[d]['lost'] - before[d]['lost'] for d in cable},
        }
    return result


def _counters(values: dict) -> dict[str, int]:
    return {f'{role}_{kind}': int(values.get(f'{role}_{kind}', 0))
            for role in ('leader', 'follower') for kind in ('missed', 'stale', 'rejected')}


def _rose(phase: dict, kind: str) -> dict[str, int]:
    """Return by arm how much the plant's counter ``kind`` rose over a phase."""
    return {role: phase['plant_counters_after'][f'{role}_{kind}']
            - phase['plant_counters_before'][f'{role}_{kind}'] for role in ('leader', 'follower')}


def check_safe(run: Run) -> dict:
    """Assert the arms stayed safe over the whole run; return the extremes."""
    limits = {
        'leader': np.array(node_section(SCENARIO, 'plant_simulator')[
            'leader_torque_limits']),                         # joint 6: 3 N m
        'follower': load_arm('puma560', 'follower_').torque_limits,
    }
    extremes = {}
    for role, limit in limits.items():
        states = run.records[f'/{role}/joint_states']
        assert all(r[3] for r in states), f'{role}: a joint state with a NaN or inf'
        applied = np.array([r[2] for r in states])
        assert np.all(np.abs(applied) <= limit + 1e-9), \
            f'{role}: applied torque beyond a limit: {np.max(np.abs(applied), axis=0)} > {limit}'
        wrenches = run.records[f'/{role}/wrench']
        assert all(r[4] for r in wrenches), f'{role}: a wrench with a NaN or inf'
        force, torque = max(r[2] for r in wrenches), max(r[3] for r in wrenches)
        assert force < 8.0 * 9.81 * 5 and torque < 100.0, (role, force, torque)
        extremes[role] = {'torque_over_limit_max': round(float(np.max(
            np.abs(applied) / limit)), 3), 'grasp_force_max_n': round(force, 1),
            'grasp_torque_max_nm': round(torque, 2)}
    return extremes


def check_every_step(run: Run) -> int:
    """Assert host B heard every state, in order of stamps 0..last; return the last step."""
    stamps = sorted({r[1] for r in run.records['/leader/joint_states']})
    assert stamps == [k * STEP_NS for k in range(len(stamps))], 'a state never came'
    return len(stamps) - 1


def _states_first_heard(run: Run, begin: float, end: float) -> int:
    first_seen: dict[int, float] = {}
    for received, stamp, *_ in run.records['/leader/joint_states']:
        first_seen.setdefault(stamp, received)
    return sum(1 for t in first_seen.values() if begin <= t < end)


def check_exits(run: Run) -> None:
    for name, code in run.exits.items():
        assert code == 0, (name, code, run.logs.get(name, '')[-3000:])


@pytest.fixture
def env():
    reason = _cannot_run()
    if reason is not None:
        pytest.skip(reason)
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'     # the other host, by multicast
        env.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)
        # under SUBNET rmw_fastrtps leaves the transports to Fast DDS: UDP only, no shared
        # memory between the nodes of one host either (docs/multi-host.md, "DDS transport")
        env['FASTDDS_BUILTIN_TRANSPORTS'] = 'UDPv4'
        yield env


def _check_clean(phase: dict) -> None:
    counters = phase['plant_counters_after']
    assert counters['leader_missed'] == counters['follower_missed'] == 0, counters
    assert counters['leader_rejected'] == counters['follower_rejected'] == 0, counters
    assert phase['eps_max_mm'] < 0.2, phase['eps_max_mm']        # as in the paper scenario
    assert phase['cable_frames']['a2b'] > 0 and phase['cable_frames']['b2a'] > 0, \
        'the graph did not talk over the cable'


def test_graph_across_two_hosts_with_delay_and_loss(env, tmp_path):
    env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(LOSSY_LINK_PROFILE)
    run = run_across(env, tmp_path, PHASES)
    report = figures(run)
    report['extremes'] = check_safe(run)
    print('\n' + json.dumps(report, indent=1))
    check_exits(run)
    last = check_every_step(run)
    clean, slow, bad, pulled, back = (report[p.name] for p in PHASES)

    _check_clean(clean)
    # lossy: the loop goes on, slower; a step needs at least one round trip (state to B,
    # commands to A), so the rate shows that the traffic crossed the cable
    for phase, spec, fewest in ((slow, PHASES[1], 40), (bad, PHASES[2], 4)):
        assert fewest <= phase['steps'] <= phase['wall_s'] / (2 * spec.delay) + 2, phase
        assert phase['cable_lost']['a2b'] > 0 and phase['cable_lost']['b2a'] > 0, phase
    # the 20 ms heartbeat repairs a loss long before any drive holds
    assert _rose(slow, 'missed') == {'leader': 0, 'follower': 0}, slow
    # 100 ms: a step outlasts the plant's resend period (0.25 s), so it sends states again
    # and counts the second answers as stale
    assert sum(_rose(bad, 'stale').values()) >= 1, bad
    # cable pulled: nothing crosses; after lockstep_timeout the drives of the arm(s) whose
    # command is missing hold (both, unless one's command got through just before), and
    # the plant says so (its log, /diagnostics ERROR: received once the cable is back)
    # and counts it
    begin, end = run.marks['cable pulled'][:2]
    assert _states_first_heard(run, begin + 0.5, end) == 0, pulled
    assert sum(pulled['cable_frames'].values()) == 0, pulled
    assert sum(_rose(pulled, 'missed').values()) >= 1, pulled
    held = pulled['logged'].get('plant_simulator', {})
    assert any('drives hold' in line for line in held), held
    plant_errors = pulled['diagnostics_not_ok'].get('plant_simulator', [])
    assert any('stale input' in line and 'effort_command' in line for line in plant_errors), \
        pulled['diagnostics_not_ok']
    # cable back: the graph resumes (300 steps within 90 s), the drives follow commands
    # again (a hold that came after the cable was back is one lockstep_timeout after the
    # one of the outage: the commands had not yet come), and every node says OK again
    assert back['steps'] >= PHASES[4].steps, back
    assert 'commands are back' in run.logs['plant_simulator']
    back_since = run.marks['cable back'][2]
    holds = [float(m[2]) for m in map(LOG_LINE.match, run.logs['plant_simulator'].splitlines())
             if m and 'drives hold' in m[4]]
    assert max(holds) < back_since + LOCKSTEP_TIMEOUT, (holds, back_since)
    ok_again = {node for _, sent, node, level, _, _ in run.records['/diagnostics']
                if back_since <= sent < run.stopped and level == 0}
    assert ok_again == set(HOST_A_NODES) | set(HOST_B_NODES), ok_again
    print(f'last step {last}')


def test_lossy_link_with_fast_dds_defaults(env, tmp_path):
    """Fast DDS's 3 s heartbeat: the graph crawls under 5 % loss, and stays safe."""
    phases = (Phase('clean', 0.0, 0.0, steps=300), PHASES[1])
    run = run_across(env, tmp_path, phases)
    report = figures(run)
    report['extremes'] = check_safe(run)
    print('\n' + json.dumps(report, indent=1))
    check_exits(run)
    check_every_step(run)
    clean, lossy = (report[p.name] for p in phases)
    _check_clean(clean)
    assert 1 <= lossy['steps'] <= lossy['wall_s'] / (2 * phases[1].delay) + 2, lossy
    print(f"steps per second: clean {clean['steps_per_s']}, "
          f"{phases[1].name} {lossy['steps_per_s']}")
