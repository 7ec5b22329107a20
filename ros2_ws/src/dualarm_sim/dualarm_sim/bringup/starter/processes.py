"""The cell's processes: starting them, stop signals, stopping them, what they used.

Every process the starter starts runs in a session of its own, bound to the starter:
- **its own session** (``setsid``): Linux's scheduler shares the CPU between sessions
  first (autogroups, ``/proc/sys/kernel/sched_autogroup_enabled``), then between the
  tasks of one. In the starter's session each node would be one task among whatever that
  session runs, and the graph as a whole one session against each busy session elsewhere;
  in its own, a node that wakes for its step is served as one session against the others.
  Ordinary users gain most (docs/realtime.md, "Beside other work, as an ordinary user");
- **bound to the starter**: it gets SIGTERM if the starter ends without stopping it (a
  SIGKILL, a crash), so no node outlives its run.

SIGINT, SIGTERM or SIGHUP (Ctrl-C, a kill, a closed terminal) at any moment stop the run:
they reach the starter alone, which sends every node started so far SIGINT, then SIGKILL
after 10 s (at once on a second signal).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import contextlib
import ctypes
import os
from pathlib import Path
import signal
import subprocess
import threading
import time

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
STOP_TIMEOUT = 10.0    # [s] from SIGINT to SIGKILL
HANG_SIGNAL = signal.SIGUSR1   # runner.HANG_SIGNAL: a hung node writes its stacks to its log
HANG_DUMP_WAIT = 0.5   # [s] given to that before the SIGKILL
PR_SET_PDEATHSIG = 1   # prctl(2): the signal a process gets when its parent thread ends
_LIBC = ctypes.CDLL(None, use_errno=True)   # loaded here: a child after fork only calls it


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


def launch(args: Sequence[str], env: Mapping[str, str], log: Path,
           preexec_fn: Callable[[], None] | None = None) -> subprocess.Popen:
    """Start a process in its own session, bound to this one, its output in the file ``log``.

    ``preexec_fn`` runs in the child after those two (scheduling.preexec). Call it inside
    :meth:`Interruption.deferred`, recording the process there too.
    """
    with open(log, 'w') as output:
        return subprocess.Popen(args, env=env, stdout=output, stderr=subprocess.STDOUT,
                                start_new_session=True,
                                preexec_fn=_bound_to(os.getpid(), preexec_fn))


def _bound_to(parent: int, then: Callable[[], None] | None) -> Callable[[], None]:
    """Return a child's set-up: SIGTERM when ``parent`` ends, then ``then``."""
    def set_up() -> None:
        _LIBC.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM))
        if os.getppid() != parent:      # the parent ended before the line above
            os._exit(1)
        if then is not None:
            then()
    return set_up


def process_usage(pid) -> dict[str, float]:
    """Return a process's memory [MB] and CPU time [s] so far (empty when it is gone).

    ``pid``: a process id or 'self'. ``rss_mb``: the peak resident set (VmHWM), which counts
    in full the pages of shared libraries every node maps (pinocchio's, rclpy's, numpy's:
    some 90 MB); ``pss_mb``: the proportional set now, those pages divided among the
    processes that share them: what the node adds to the machine's memory.
    """
    try:
        status = Path(f'/proc/{pid}/status').read_text()
        cpu = process_cpu_seconds(pid)
        rollup = Path(f'/proc/{pid}/smaps_rollup').read_text()
    except OSError:
        return {}

    def kilobytes(text: str, key: str) -> int:
        return next((int(line.split()[1]) for line in text.splitlines()
                     if line.startswith(key)), 0)

    return {'rss_mb': kilobytes(status, 'VmHWM:') / 1024.0,
            'pss_mb': kilobytes(rollup, 'Pss:') / 1024.0, 'cpu_s': cpu}


def process_cpu_seconds(pid) -> float:
    """Return a process's user + system CPU time so far [s], its threads' included.

    ``pid``: a process id or 'self'; OSError when it is gone.
    """
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')   # utime + stime


def stop_processes(processes, interruption: Interruption | None = None,
                   usage: dict[str, dict[str, float]] | None = None) -> dict[str, int]:
    """SIGINT every process, as Ctrl-C would; SIGKILL what is still there after STOP_TIMEOUT.

    A second stop signal noted by ``interruption`` (a second Ctrl-C) kills at once; a first
    one that comes while the processes stop (a run that ended as a Ctrl-C came) only joins
    the stop: killed at once, the nodes that stopped cleanly were reported failed. Just
    before its SIGINT, each process's peak memory and CPU time go into ``usage`` (by name).
    """
    def hurry() -> bool:
        return interruption is not None and interruption.count > 1

    def wait(process, until: float) -> None:
        while process.poll() is None and time.monotonic() < until and not hurry():
            try:
                process.wait(timeout=0.05)
            except subprocess.TimeoutExpired:
                pass

    for name, process in processes:
        if process.poll() is None:
            if usage is not None:
                usage[name] = process_usage(process.pid)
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
