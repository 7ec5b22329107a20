"""A node hung at the starter's stop writes where it hung to its log before the SIGKILL.

About once in 200 stops a node ignored its SIGINT and was SIGKILLed 10 s later with
nothing in its log. The starter now sends runner.HANG_SIGNAL first, on which every node
(runner.run_node) dumps every thread's stack; a node that is not hung carries on.
"""

import signal
import subprocess
import sys
import threading
import time

from ros_graph import graph_environment, private_domain, start_node

from dualarm_control.transport import runner
from dualarm_sim.bringup.starter import processes

HUNG = """
import faulthandler, signal, sys, time
faulthandler.register(signal.SIGUSR1, all_threads=True)
signal.signal(signal.SIGINT, signal.SIG_IGN)
def stuck_in_teardown():
    while True:
        time.sleep(0.01)
print('ready', flush=True)
stuck_in_teardown()
"""


def test_the_starter_and_the_nodes_agree_on_the_signal():
    assert processes.HANG_SIGNAL == runner.HANG_SIGNAL == signal.SIGUSR1


def test_a_process_that_ignores_sigint_leaves_its_stack_then_is_killed(monkeypatch):
    monkeypatch.setattr(processes, 'STOP_TIMEOUT', 1.0)
    process = subprocess.Popen([sys.executable, '-c', HUNG], stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
    assert process.stdout.readline().strip() == 'ready'
    start = time.monotonic()
    exits = processes.stop_processes([('hung', process)])
    assert exits == {'hung': -signal.SIGKILL}
    assert time.monotonic() - start < 5.0
    output = process.stdout.read()
    assert 'stuck_in_teardown' in output and 'Current thread' in output, output


def test_a_node_that_is_not_hung_dumps_and_carries_on_then_stops_cleanly():
    with private_domain() as domain_id:
        node = start_node('dualarm_control', 'leader_position_controller',
                          graph_environment(domain_id))
        lines = []
        reader = threading.Thread(target=lambda: lines.extend(node.stdout), daemon=True)
        reader.start()
        deadline = time.monotonic() + 30.0
        while not any('[leader_position_controller]' in line for line in lines):
            assert time.monotonic() < deadline and node.poll() is None, ''.join(lines)
            time.sleep(0.05)        # its first log line: made (after the handler's set-up)
        while not any(' in spin' in line for line in lines):    # until it dumps from spin
            assert time.monotonic() < deadline and node.poll() is None, ''.join(lines)
            node.send_signal(runner.HANG_SIGNAL)
            time.sleep(0.5)
        assert node.poll() is None
        node.send_signal(signal.SIGINT)
        code = node.wait(timeout=10)
        reader.join(timeout=5)
    assert code == 0, ''.join(lines)
    assert any('Current thread' in line for line in lines)
