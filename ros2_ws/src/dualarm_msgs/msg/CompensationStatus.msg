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

# Strategy 1 ('load_estimation'): the load is known once load_estimator reports it
# converged; from then on the supervisor shares the known load's wrench F0 (Eqs. 33-34)
# between the arms by the optimal load distribution (Eqs. 53-54, Zheng & Luh 1988).
# True once a converged estimate is in use.
bool load_known
# The estimate in use: mass [kg] (0 when none).
float64 load_mass
# Share of the distribution in what the arms are sent: 0 before the load is known (Strategy
# 2 holds the leader within its limits meanwhile), rising to 1 over the handover time [1].
float64 handover
# F1: the leader's feed-forward share, the wrench it exerts on the object, in
# header.frame_id about its origin [N, N m] (zero without Strategy 1).
geometry_msgs/Wrench leader_feedforward_wrench
# The distribution's smallest torque margin over both arms, limit - |T| [N m] (a negative
# value: no split meets every limit), and whether every joint is within its limit.
float64 distribution_min_margin
bool distribution_feasible
