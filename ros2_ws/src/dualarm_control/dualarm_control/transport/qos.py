"""The cell's QoS profiles, in one place so that every publisher and subscriber agree.

- LOOP_QOS: state, command and wrench topics of the control loop, as published, and as
  taken in lockstep. Reliable: in lockstep a lost message stalls a step until it is
  resent. Depth 1000: a reliable KEEP_LAST writer can repair only what is still in its
  history, and drops its oldest sample even if a reader has not acknowledged it, so the
  depth is how many steps a reader may fall behind (the recorder flushing a chunk, a
  monitor or a test's listener on a loaded machine) and still get every sample. Depths of
  10 and 100 are too few on a loaded machine; 1000 costs about 1 MB a node.
- :func:`loop_input_qos` ``realtime``: what a node of a realtime loop takes its inputs
  with: best effort, the newest ``depth`` messages only (the exchange protocol's
  "newest state answered, older ones dropped"; a reliable reader would hold a newer
  sample back until a lost older one is repaired). A best-effort reader matches the
  reliable writers.
- LATCHED_QOS: values set once (the true load, a desired wrench): transient local, depth 1,
  so that a node that joins late still gets the last one.
"""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from dualarm_control.exchange import ARM_INPUT_DEPTH

LOOP_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def loop_input_qos(clock_mode: str, depth: int = ARM_INPUT_DEPTH) -> QoSProfile:
    """Return the QoS a loop node subscribes its inputs with in ``clock_mode``."""
    if clock_mode == 'lockstep':
        return LOOP_QOS
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT)
