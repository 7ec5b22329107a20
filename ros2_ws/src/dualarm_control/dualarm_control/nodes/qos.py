"""The cell's QoS profiles, in one place so that every publisher and subscriber agree.

- LOOP_QOS: state, command and wrench topics of the control loop. Reliable: in lockstep a
  lost message stalls a step until it is resent. Depth 1000: a reliable KEEP_LAST writer
  can repair only what is still in its history, and drops its oldest sample even if a
  reader has not acknowledged it, so a reader that falls behind (the recorder flushing a
  chunk, a monitor or a test's listener on a loaded machine) lost samples: 24 of 1494 in a
  1.5 s run with depth 10; with depth 100 (0.1 s at 1 kHz) a test listener still lost
  /leader/tracking samples on a machine loaded 14 deep once the graph ran 3x faster. 1000
  steps (1 s) cost about 1 MB more per node (RSS 133-143 MB either way, measured).
- LATCHED_QOS: values set once (the true load, a desired wrench): transient local, depth 1,
  so that a node that joins late still gets the last one.
"""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LOOP_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
