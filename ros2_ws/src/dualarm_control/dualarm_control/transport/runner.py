"""Start, spin and stop a node the same way in every executable of the cell.

Every process of the cell (each node's executable, and the starter with its monitor and,
``--composed``, every node) spins on :func:`make_executor`: rclpy's EventsExecutor, which
dispatches from C++ without rebuilding a wait set per callback (which costs the
SingleThreadedExecutor about half of a step's CPU), or the SingleThreadedExecutor when
``DUALARM_EXECUTOR=single`` is set (for comparison; see scripts/bench.py). The
EventsExecutor's own ``spin()`` busy-loops at 100 % CPU and does not return on SIGINT,
SIGTERM or ``rclpy.shutdown()`` in this rclpy; :func:`spin` therefore calls ``spin_once``
with a timeout while the context is up, which stops within SPIN_TIMEOUT of any of them.

Before it spins, every process moves what it built at start (modules, pinocchio models,
parameters: some 10^5 objects) out of reach of Python's cyclic garbage collector
(:func:`freeze_heap`). A full collection would traverse all of them again, for tens of
milliseconds each time: tens of 1 ms steps missed in a composed --realtime run.
"""

from __future__ import annotations

from collections.abc import Callable
import faulthandler
import gc
import os
import signal
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from dualarm_control.nodes.parameters import STARTUP_PARAMETER_ERRORS
from dualarm_control.transport import cdr_endpoints, scheduling

EXECUTORS = ('events', 'single')
EXECUTOR_VARIABLE = 'DUALARM_EXECUTOR'
SPIN_TIMEOUT = 0.1     # [s] the longest one spin_once waits: how late a stop is noticed
TEARDOWN_TIMEOUT = 5.0  # [s] after the spin ends: a node still tearing down is hung
HANG_SIGNAL = signal.SIGUSR1   # dumps every thread's traceback to stderr (the node's log)


def executor_kind() -> str:
    """Return the executor the cell uses: ``$DUALARM_EXECUTOR`` or ``events``."""
    kind = os.environ.get(EXECUTOR_VARIABLE, '') or 'events'
    if kind not in EXECUTORS:
        raise ValueError(f'{EXECUTOR_VARIABLE} must be one of {EXECUTORS}, got {kind!r}')
    return kind


def make_executor(context=None):
    """Return a new executor of :func:`executor_kind` on ``context`` (default: the global)."""
    if executor_kind() == 'single':
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context)


def freeze_heap() -> None:
    """Collect the garbage, then exempt every object alive now from later collections.

    ``gc.freeze``: the objects stay alive and are freed as usual when their references go
    (it is the cyclic collector that no longer visits them; a cycle among them is never
    collected, so call this once the long-lived state is built, or on objects kept to the
    end). O(1): it moves the generations' lists to the permanent one.
    """
    gc.collect()
    gc.freeze()


def spin(executor, context=None, stopped: Callable[[], bool] = lambda: False) -> None:
    """Spin ``executor`` until its context shuts down or ``stopped()`` (checked per spin).

    Never ``executor.spin()`` (see the module's docstring).
    """
    while rclpy.ok(context=context) and not stopped():
        executor.spin_once(timeout_sec=SPIN_TIMEOUT)


class StopRequest:
    """SIGINT and SIGTERM noted as a request to stop, never raised into a callback.

    rclpy's own handlers shut the context down from the signal and let Python raise
    KeyboardInterrupt wherever the main thread is: once inside the recorder's flush of its
    bag (mcap's chunk half written), whose close then failed, the bag without its summary,
    the recorder's exit 1. With these the spin ends after the callback running, within
    SPIN_TIMEOUT, and the node shuts down in order. A second signal while it still spins
    (a callback that does not end: Ctrl-C twice) raises KeyboardInterrupt there, as rclpy's
    would have at the first; once the spin is over (``spinning`` false: the node's
    teardown, which has its own TEARDOWN_TIMEOUT) signals are only noted.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        """Note no signal yet."""
        self.received: int | None = None
        self.spinning = False

    def install(self) -> None:
        """Take SIGINT and SIGTERM (call from the main thread, before rclpy.init)."""
        for number in self.SIGNALS:
            signal.signal(number, self._handler)

    def _handler(self, number, frame) -> None:
        del frame
        if self.received is not None and self.spinning:
            self.spinning = False
            raise KeyboardInterrupt(f'a second {signal.Signals(number).name}')
        self.received = self.received or number

    def __call__(self) -> bool:
        """Whether a stop was asked for."""
        return self.received is not None


def run_node(make_node: Callable[[], Node], name: str, args=None) -> None:
    """Run ``make_node()`` until Ctrl-C / SIGTERM; exit 2 naming a bad parameter at start.

    SIGINT and SIGTERM end the spin between callbacks (:class:`StopRequest`), then the node
    shuts down (its ``on_shutdown`` first). An error raised from inside rclpy while the
    context goes down (an external shutdown) is no fault when the context is down within
    0.5 s of it, and the exit stays clean; otherwise the error is raised.
    """
    # a process the starter finds hung at its stop gets SIGUSR1 first: every thread's stack
    # goes to the log, where the hang can be read (SIGUSR1's default would end the process)
    faulthandler.register(HANG_SIGNAL, all_threads=True)
    stop = StopRequest()
    stop.install()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = make_node()
    except STARTUP_PARAMETER_ERRORS as error:
        rclpy.logging.get_logger(name).fatal(str(error))
        rclpy.try_shutdown()
        sys.exit(2)
    moved = cdr_endpoints.install(node)
    node.get_logger().debug(f"CDR in Python on {', '.join(moved) or 'no topic'}")
    executor = make_executor()
    try:
        executor.add_node(node)
        freeze_heap()
        stop.spinning = True
        spin(executor, stopped=stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:                   # noqa: BLE001 - re-raised unless shutting down
        deadline = time.monotonic() + 0.5
        while rclpy.ok() and time.monotonic() < deadline:
            time.sleep(0.01)
        if rclpy.ok():
            raise
    finally:
        stop.spinning = False
        scheduling.relinquish()          # a real-time process tears down as an ordinary one
        # a teardown hung in rclpy or DDS (seen once in ~200 stops: a node SIGKILLed by the
        # starter 10 s after its SIGINT, nothing in its log) prints every thread's
        # traceback to the log and exits 1 instead
        faulthandler.dump_traceback_later(TEARDOWN_TIMEOUT, exit=True)
        on_shutdown = getattr(node, 'on_shutdown', None)
        if on_shutdown is not None:
            on_shutdown()
        executor.remove_node(node)
        node.destroy_node()
        # the executor and the node are released here, under the guard: released as this
        # function returned, a node once hung in rclpy's handle release (EventHandler
        # __exit__ under main) beside a busy machine, and the starter killed it 10 s later
        executor.shutdown(timeout_sec=1.0)
        del executor, node, on_shutdown
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
        # torn down: the interpreter's finalization puts SIGINT and SIGTERM back to their
        # default, so a second signal now (a Ctrl-C of the process group, then the
        # starter's own SIGINT) killed a node that was exiting cleanly (exit -2, seen under
        # load); ignored, the process ends on its own with its own code
        for number in StopRequest.SIGNALS:
            signal.signal(number, signal.SIG_IGN)
