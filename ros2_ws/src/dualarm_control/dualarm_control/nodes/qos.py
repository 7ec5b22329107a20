"""The cell's QoS profiles, in one place so that every publisher and subscriber agree.

- LOOP_QOS: state, command and wrench topics of the control loop. Reliable: in lockstep a
  lost message stalls a step until it is resent; depth 10 absorbs a short stall.
- LATCHED_QOS: values set once (the true load, a desired wrench): transient local, depth 1,
  so that a node that joins late still gets the last one.
"""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LOOP_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
