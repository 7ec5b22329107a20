"""The cell's QoS profiles, in one place so that every publisher and subscriber agree.

- LOOP_QOS: state, command and wrench topics of the control loop. Reliable: in lockstep a
  lost message stalls a step until it is resent. Depth 100: a reliable writer can repair
  only what is still in its history, so a reader that falls behind for a moment (the
  estimator projecting its estimate, the recorder flushing a chunk, a loaded machine) lost
  samples with depth 10 (24 of 1494 in a 1.5 s run over UDP); 100 steps is 0.1 s at 1 kHz.
- LATCHED_QOS: values set once (the true load, a desired wrench): transient local, depth 1,
  so that a node that joins late still gets the last one.
"""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LOOP_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
