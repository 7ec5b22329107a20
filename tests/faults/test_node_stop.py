"""A node's SIGINT or SIGTERM ends its spin between callbacks, never inside one.

rclpy's own handlers let Python raise KeyboardInterrupt wherever the main thread is: once in
CI inside the recorder's flush of its bag (mcap's chunk half written), whose close then
failed and the recorder exited 1. runner.run_node now notes the signal, lets the callback
running finish, and shuts the node down in order. Here a node signals itself in the middle
of a callback that goes on working after it; and a second signal (Ctrl-C twice) ends a
callback that does not end.
"""

import signal
import subprocess
import sys
import time

import pytest
from ros_graph import graph_environment, private_domain

NODE = """
import os, signal, sys, time
from rclpy.node import Node
from dualarm_control.transport.runner import run_node

class Busy(Node):
    def __init__(self):
        super().__init__('busy')
        self.create_timer(0.05, self.work_callback)

    def work_callback(self):
        print('callback started', flush=True)
{body}

    def on_shutdown(self):
        print('shut down in order', flush=True)

run_node(Busy, 'busy')
print('run_node returned', flush=True)
"""
# the callback signals itself, then runs Python bytecode the signal could land in
SIGNALLED = """
        os.kill(os.getpid(), signal.SIG{name})
        total = 0
        for k in range(2_000_000):
            total += k
        print('callback finished', total, flush=True)"""
# a callback that does not end in time
STUCK = """
        end = time.monotonic() + 30.0
        while time.monotonic() < end:
            pass
        print('callback finished', flush=True)"""


@pytest.mark.parametrize('name', ['INT', 'TERM'])
def test_a_signal_inside_a_callback_lets_it_finish_then_stops(name):
    with private_domain() as domain_id:
        node = NODE.format(body=SIGNALLED.format(name=name))
        run = subprocess.run([sys.executable, '-c', node], env=graph_environment(domain_id),
                             capture_output=True, text=True, timeout=60)
    output = run.stdout + run.stderr
    assert run.returncode == 0, output
    assert output.count('callback started') == 1, output      # no callback after the stop
    for line in ('callback finished 1999999000000', 'shut down in order', 'run_node returned'):
        assert line in output, output
    assert 'KeyboardInterrupt' not in output and 'Traceback' not in output, output


def test_a_second_signal_ends_a_callback_that_does_not_end():
    # the first SIGINT waits for the callback (as above); a second one, as Ctrl-C twice
    # in a terminal, cuts it short and the node still shuts down in order
    with private_domain() as domain_id:
        node = subprocess.Popen([sys.executable, '-c', NODE.format(body=STUCK)],
                                env=graph_environment(domain_id), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        try:
            assert node.stdout.readline().strip() == 'callback started'
            node.send_signal(signal.SIGINT)
            with pytest.raises(subprocess.TimeoutExpired):
                node.wait(timeout=1.0)                   # the first only asks
            started = time.monotonic()
            node.send_signal(signal.SIGINT)
            output = node.communicate(timeout=20)[0]
            waited = time.monotonic() - started
        finally:
            node.kill()
            node.wait()
    assert node.returncode == 0, output
    assert waited < 10.0, output
    assert 'callback finished' not in output, output
    for line in ('shut down in order', 'run_node returned'):
        assert line in output, output
