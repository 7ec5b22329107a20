# How well the leader tracks its reference, published once per control step.
#
# The leader carries the object along its path by position control (seed paper, Section 3);
# when a joint needs more torque than it has (Eq. 23), its end-effector position error
# eps = |x1 - x1d| (Eq. 24) grows past the bound delta, and the supervisor compensates.
#
# All units are SI.

# stamp: time of the leader state this answers [s]; frame_id: frame of position_error (world).
std_msgs/Header header

# End-effector position error x1 - x1d [m], in header.frame_id.
geometry_msgs/Vector3 position_error
# eps = |x1 - x1d| (Eq. 24) [m].
float64 position_error_norm
# Its bound delta [m] (the paper: 0.004 in = 1.016e-4 m).
float64 position_error_bound
# eps > delta.
bool error_exceeds_bound

# Leader joint names, in the order of the arrays below.
string[] joint_names
# Joint position error q_d - q [rad].
float64[] joint_position_error
# Torque the control law asked for, before the drives' limit [N m].
float64[] torque_required
# Each joint's torque limit [N m].
float64[] torque_limit
# Eq. 23: |torque_required| >= torque_limit.
bool[] joint_at_torque_limit
