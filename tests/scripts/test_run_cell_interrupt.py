"""Ctrl-C (SIGINT), SIGTERM or SIGHUP stop scripts/run_cell.py cleanly at any moment.

The starter runs in its own session, as from a terminal; the signal goes to its whole
process group (a terminal's Ctrl-C) or to the starter alone (`kill -INT <pid>`): the same,
since every node runs in a session of its own and hears only the starter. Before the
signal every process of the starter's tree is read from /proc; after the starter exits
each of them must be gone within a few seconds, and so when the starter is SIGKILLed.
"""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'scripts' / 'run_cell.py'
NODES = 5                       # started by run_cell.py (the recorder is a sixth)
INTERRUPTED = 130               # run_cell.py's exit code when a stop signal ended it


def _stat(pid: int) -> tuple[int, str, int] | None:
    """Return (parent pid, state, start time in clock ticks) of a process, None if gone."""
    try:
        text = Path(f'/proc/{pid}/stat').read_text()
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    fields = text[text.rindex(')') + 2:].split()    # after "pid (comm) "
    return int(fields[1]), fields[0], int(fields[19])


def descendants(root: int) -> dict[int, int]:
    """Return every process below ``root`` (walking /proc): pid -> start time."""
    children: dict[int, list[tuple[int, int]]] = {}
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            stat = _stat(int(entry.name))
            if stat is not None:
                children.setdefault(stat[0], []).append((int(entry.name), stat[2]))
    found, todo = {}, [root]
    while todo:
        for pid, start in children.get(todo.pop(), []):
            found[pid] = start
            todo.append(pid)
    return found


def alive(pid: int, start: int) -> bool:
    """Return whether that process (not a later one with its pid) still runs (not a zombie)."""
    stat = _stat(pid)
    return stat is not None and stat[2] == start and stat[1] != 'Z'


def left_behind(tree: dict[int, int], grace: float) -> list[int]:
    """Return the processes of ``tree`` still there after ``grace`` s (SIGKILLed after)."""
    deadline = time.monotonic() + grace
    while any(alive(pid, start) for pid, start in tree.items()) and (
            time.monotonic() < deadline):
        time.sleep(0.05)
    left = [pid for pid, start in tree.items() if alive(pid, start)]
    for pid in left:                            # do not leave them to the next test
        os.kill(pid, signal.SIGKILL)
    return left


def wait_for(condition, timeout: float, what: str, process: subprocess.Popen) -> None:
    """Poll ``condition`` every 20 ms; fail naming ``what`` (with the starter's output)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if process.poll() is not None:
            pytest.fail(f'run_cell.py ended (exit {process.returncode}) before {what}:\n'
                        f'{process.communicate()[0]}')
        if time.monotonic() > deadline:
            process.kill()
            pytest.fail(f'timed out after {timeout} s waiting for {what}')
        time.sleep(0.02)


def start_cell(report: Path, *extra: str) -> subprocess.Popen:
    """Start run_cell.py in its own session (a terminal's job), localhost discovery only."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env.pop('ROS_STATIC_PEERS', None)
    # the starter takes a free private ROS_DOMAIN_ID (100-199) under a lock: one per test
    return subprocess.Popen([sys.executable, str(SCRIPT), '--report', str(report), *extra],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)


def log_says(path: Path, text: str) -> bool:
    return path.is_file() and text in path.read_text(errors='replace')


@pytest.mark.parametrize('moment, target, signal_number, record', [
    ('spawning', 'group', signal.SIGINT, False),     # Ctrl-C as the first node is started
    ('starting', 'group', signal.SIGINT, False),     # Ctrl-C while the nodes start up
    ('starting', 'starter', signal.SIGINT, True),    # kill -INT while they start, recording
    ('running', 'group', signal.SIGINT, True),       # Ctrl-C mid-run, recording
    ('running', 'starter', signal.SIGTERM, False),   # kill (SIGTERM) mid-run
    ('running', 'starter', signal.SIGINT, True),     # kill -INT mid-run, recording
])
def test_a_stop_signal_ends_the_run_and_leaves_no_process(tmp_path, moment, target,
                                                          signal_number, record):
    report = tmp_path / 'run'
    # long enough that "running" is mid-run on any machine: the run never ends by itself
    # (heavy_gravity: its path decelerates to rest and holds, so any duration is safe; the
    # default scenario's printed paper path is refused past its velocity step at 3.963 s)
    args = ['--scenario', 'heavy_gravity', '--duration', '60'] + (
        [] if record else ['--no-record'])
    cell = start_cell(report, *args)
    try:
        if moment == 'spawning':
            # the starter is still starting the others
            wait_for(lambda: len(descendants(cell.pid)) >= 1, 60.0, 'a first node', cell)
        elif moment == 'starting':
            # every node's process exists: they are importing, or creating their nodes
            wait_for(lambda: len(descendants(cell.pid)) >= NODES + record, 60.0,
                     'every node process', cell)
        else:
            wait_for(lambda: log_says(report / 'plant_simulator.log', 'started by /sim/start'),
                     120.0, 'the plant to start stepping', cell)
        tree = descendants(cell.pid)
        assert len(tree) >= (1 if moment == 'spawning' else NODES + record), tree
        if target == 'group':
            os.killpg(cell.pid, signal_number)
        else:
            cell.send_signal(signal_number)
        output, _ = cell.communicate(timeout=60.0)
    finally:
        if cell.poll() is None:
            os.killpg(cell.pid, signal.SIGKILL)
            cell.wait()
    left = left_behind(tree, 5.0)
    assert not left, f'processes left behind: {left}\n{output}'
    name = signal.Signals(signal_number).name
    assert cell.returncode == INTERRUPTED, output
    assert f'run_cell: interrupted by {name}: every node stopped' in output
    result = json.loads((report / 'report.json').read_text())
    assert result['interrupted'] == name and not result['ok']
    assert result['failure'] == f'interrupted by {name}'
    assert result['verdict']['verdict'] == 'interrupted'
    steps = result['steps']
    assert result['verdict']['reasons'][0] == f'stopped by {name} after {steps} steps'
    assert f'verdict                      interrupted: stopped by {name}' in output
    if moment == 'running':
        assert result['steps'] > 0                  # it was stepping
    if record and moment == 'running':
        # the recorder is stopped last: the bag it leaves is whole and readable
        from dualarm_sim.bringup.bag import read_messages

        assert sum(1 for _ in read_messages(report / 'run')) > 0
        # the report covers what the bag holds: the starter stops the nodes first and the
        # recorder last, and the steps the plant took meanwhile are in both
        stamps = bag_stamps(report / 'run')
        period = result['control_period_s']
        assert result['steps'] == len(stamps['/leader/tracking']) > 0
        ticked = round(max(stamps['/leader/joint_states']) * 1e-9 / period)
        assert result['record']['ticked'] == ticked
        applied = [s for s in stamps['/leader/tracking'] if s * 1e-9 < (ticked - 0.5) * period]
        assert result['record']['steps'] == len(applied)


def test_no_node_outlives_a_starter_killed_mid_run(tmp_path):
    """SIGKILL leaves the starter no chance to stop anyone: each node, in a session of its
    own, gets SIGTERM as the starter ends (processes.launch) and stops by itself."""
    report = tmp_path / 'run'
    cell = start_cell(report, '--scenario', 'heavy_gravity', '--duration', '60')
    try:
        wait_for(lambda: log_says(report / 'plant_simulator.log', 'started by /sim/start'),
                 120.0, 'the plant to start stepping', cell)
        tree = descendants(cell.pid)
        assert len(tree) >= NODES + 1, tree                 # with the recorder
        cell.kill()
        cell.communicate(timeout=60.0)
    finally:
        if cell.poll() is None:
            os.killpg(cell.pid, signal.SIGKILL)
            cell.wait()
    left = left_behind(tree, 30.0)
    assert not left, f'processes left behind: {left}'


def bag_stamps(bag: Path) -> dict[str, set[int]]:
    """Return each topic's distinct header stamps [ns] in a bag."""
    import struct

    from dualarm_sim.bringup.bag import read_messages

    stamps: dict[str, set[int]] = {}
    for topic, _, data, *_ in read_messages(bag):
        if topic in ('/leader/tracking', '/leader/joint_states'):
            sec, nanosec = struct.unpack_from('<iI', data, 4)
            stamps.setdefault(topic, set()).add(sec * 1_000_000_000 + nanosec)
    return stamps


SLOW_STOP = """
import signal, sys, time
signal.signal(signal.SIGINT, lambda *_: (time.sleep(0.5), sys.exit(0)))
print('ready', flush=True)
time.sleep(60)
"""


@pytest.mark.parametrize('signals, code', [(1, 0), (2, -signal.SIGKILL)])
def test_a_first_signal_in_the_clean_up_joins_the_stop_a_second_hurries_it(signals, code):
    """A Ctrl-C that comes as a run ends (its processes already being stopped) lets them end
    as they do; only a second one kills them at once (a run that ended cleanly was reported
    failed, every node -9, when the first one already did)."""
    from dualarm_sim.bringup.starter.processes import Interruption, stop_processes

    child = subprocess.Popen([sys.executable, '-c', SLOW_STOP], stdout=subprocess.PIPE,
                             text=True)
    assert child.stdout.readline().strip() == 'ready'
    interruption = Interruption()
    interruption.hold()                       # the clean-up: signals are only noted
    for _ in range(signals):
        interruption._handler(signal.SIGINT, None)
    assert interruption.pending and interruption.received == 'SIGINT'
    exits = stop_processes([('slow', child)], interruption)
    assert exits == {'slow': code}
