# Estimate of the inertial parameters of the rigid load that both arms hold.
#
# Strategy 1 of the seed paper (Section 2): the load's 10 inertial parameters are identified
# by least squares from the two wrist force/torque sensors and the arms' motion
# (Eqs. 19-22). The parameters are expressed at the origin and in the axes of the frame named
# by header.frame_id (the paper uses the follower's end effector, so by default
# `follower_ft_sensor`). The simulator publishes the true load in the same message on
# /sim/load_parameters, so that an estimate and the truth compare field by field.
#
# All units are SI.

# stamp: time of the newest sample used [s]; frame_id: frame of the centre of mass,
# the inertia axes and the parameter vector.
std_msgs/Header header

# Status of the estimate.
uint8 STATUS_COLLECTING = 0        # not enough data yet: the numbers are not an estimate
uint8 STATUS_CONVERGED = 1         # excited data, consistent result, covariance below bound
uint8 STATUS_ILL_CONDITIONED = 2   # data cannot identify all 10 parameters (see condition_number)
uint8 STATUS_FROZEN = 3            # estimate held, updates stopped (on request or on a fault)
uint8 STATUS_INCONSISTENT = 4      # least-squares result is not a physical rigid body
uint8 STATUS_GROUND_TRUTH = 5      # the true load (from the simulator), not an estimate
uint8 status
# Human-readable reason for the status, e.g. which parameters are unidentifiable.
string status_message

# Load mass [kg].
float64 mass
# Centre of mass of the load [m], in header.frame_id (r2 of Eq. 11 for the follower frame).
geometry_msgs/Vector3 center_of_mass
# Inertia tensor about the centre of mass [kg m^2], axes of header.frame_id
# (I_c of Eq. 2), row-major 3x3, symmetric.
float64[9] inertia

# The 10 parameters L of Eq. 19 at the origin of header.frame_id, in this order:
# [m [kg], m*cx, m*cy, m*cz [kg m], Ixx, Ixy, Ixz, Iyy, Iyz, Izz [kg m^2]],
# where I = I_c + m (|c|^2 E - c c^T) is the inertia about the frame origin (Eq. 16).
float64[10] parameters
# Covariance of `parameters`, row-major 10x10, in the squared units of each pair.
# All zeros when unknown.
float64[100] parameter_covariance

# Condition number of the stacked, column-scaled regressor W of Eq. 21 [1]; large (or inf)
# means the motion did not excite every parameter.
float64 condition_number
# Number of 6-D wrench samples (rows of 6 in W) used.
uint32 sample_count
# Root mean square of the wrench residual F_t - W L per axis [N, N, N, N m, N m, N m].
float64[6] residual_rms
# Constant offset of the two sensors' combined wrench (the arms' total wrench on the load,
# at the origin of header.frame_id, in its axes) [N, N, N, N m, N m, N m]: what sensors
# zeroed with the load already held add. Estimated with the parameters; zeros when not.
float64[6] wrench_offset
# True when mass > 0 and the inertia about the centre of mass is positive definite and obeys
# the triangle inequalities (a physically consistent rigid body).
bool physically_consistent
