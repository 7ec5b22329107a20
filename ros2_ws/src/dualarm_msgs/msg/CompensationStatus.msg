# State of the compensation supervisor, published once per control step.
#
# Strategy 2 of the seed paper (Section 3): when the leader's end-effector position error
# passes its bound delta (Eqs. 23-24), the supervisor computes a compensating joint torque
# dT1 (Eqs. 25, 42-46) and turns it into the compensating wrench dF1 (Eq. 26) that the
# follower adds by force control (Eqs. 27-29).
#
# All units are SI.

# stamp: time of the leader state this status was computed from [s];
# frame_id: frame of compensation_wrench (world).
std_msgs/Header header

# Active strategy: 'none', 'force_compensation' or 'load_estimation'.
string strategy
# True while the compensating wrench is applied (error above delta, with hysteresis).
bool compensation_active

# Leader end-effector position error eps = |x1 - x1d| (Eq. 24) [m].
float64 position_error
# Its bound delta [m] (the paper: 0.004 in = 1.016e-4 m).
float64 position_error_bound

# Leader joint names, in the order of the per-joint arrays below.
string[] joint_names
# Which leader joints are at their torque limit (Eq. 23).
bool[] joint_at_torque_limit
# Magnitude of the compensating torque |dT1| = |J1^T kp eps| (Eq. 25) [N m].
float64 torque_correction_norm
# Compensating torque dT1 per leader joint (Eq. 46) [N m].
float64[] torque_correction
# Components of B1' = B1 + J1^T F2 (Eq. 39) along (J1^T F_ou)_u (b1) and along the
# orthonormal direction (J1^T F_x)_u (b2), as in Eq. 42 [N m].
float64 b1
float64 b2

# The wrench the follower adds on the object (Eq. 28: F2' = F2 + dF1), in header.frame_id,
# about its origin [N, N m]. It changes the leader's torque by dT1 = -J1^T dF1 (Eq. 41); the
# paper's Eq. 26 writes the same wrench as the leader feels it, (J1^T)^-1 dT1 = -dF1.
geometry_msgs/Wrench compensation_wrench
