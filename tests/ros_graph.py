"""Helpers for tests that run a real ROS 2 graph: private domains, processes, waiting."""

from __future__ import annotations

from collections.abc import Callable
import contextlib
import fcntl
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

import pytest

# Fast DDS maps a domain id to UDP ports; ids up to 232 fit on Linux. Tests take 100-199 and
# leave the low ids to people's own graphs.
DOMAIN_RANGE = range(100, 200)


@contextlib.contextmanager
def private_domain():
    """Hold a ROS_DOMAIN_ID that no other test process on this machine holds."""
    lock_dir = Path(tempfile.gettempdir())
    for domain_id in DOMAIN_RANGE:
        handle = open(lock_dir / f'dualarm-ros-domain-{domain_id}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        try:
            yield domain_id
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        return
    pytest.fail(f'no free ROS domain id in {DOMAIN_RANGE}')


def graph_environment(domain_id: int) -> dict[str, str]:
    """Return os.environ for a process of a private graph: its domain, localhost only."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_STATIC_PEERS', None)
    env['PYTHONUNBUFFERED'] = '1'
    return env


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
