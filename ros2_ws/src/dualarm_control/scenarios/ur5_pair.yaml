# Two UR5s of example-robot-data (no armature, the URDF's torque limits 150/150/150/28/28/28
# N m) on one table, facing each other 1.38 m apart, hold a 2.5 kg bar from above, their
# grasps 0.3 m apart with the centre of mass between them. Gravity on; wrist sensors with
# the noise of a real F/T sensor at 1 kHz and zeroed with the load held (a constant offset
# each), as in estimation.yaml. The leader runs the excitation trajectory about q_i for
# load_estimator; the follower holds on by force control.
#
# The layout is symmetric: the follower's base is the leader's turned by pi about the
# vertical through the bar's centre of mass, and so is its grasp, so the follower closes the
# chain at q_i with the leader's own joint angles (its inverse kinematics starts there).
# At q_i = (0, -74.5, 108.9, -124.4, -90, 0) deg the tool flange points down at
# (0.532, 0.109, 0.195) m of its base: elbow bent, wrist 2 at -90 deg, far from the UR5's
# elbow, wrist and shoulder singularities.
#
# Measured over the whole 10 s excitation (the graph's laws in one loop, lockstep):
# - singularities: smallest singular value of either arm's 6x6 Jacobian >= 0.22 (largest
#   1.8), |sin q3| >= 0.89, |sin q5| >= 0.95, the wrist (joint 5) >= 0.40 m off the base
#   axis, on both arms;
# - joints: within 0.31 rad of q_i on the leader, 0.70 rad on the follower, all >= 1.09 rad
#   from their limits;
# - torques (required / limit, max): leader 0.28, follower 0.43 with force_compensation
#   (the leader sags under the unknown bar, eps 1.80 mm at 0.07 s, until the follower takes
#   it over; eps <= 0.11 mm after 1 s); leader 0.32, follower 0.23 with strategy none
#   (eps 2.5 mm throughout);
# - the estimate (estimate_bias, noisy and offset sensors) at 10 s: mass 0.014 %, CoM
#   0.07 mm, inertia 0.39 %; after 2 s (tests/graph/test_ur5_scenario.py, the graph): see there.
/**/plant_simulator:
  ros__parameters:
    duration: 10.0                    # [s] the excitation
    load_mass: 2.5                    # [kg]
    load_lift_time: 0.5               # [s] the bar starts on a fixture that lets go within
                                      # this, as lift_and_carry's does
    load_inertia: [0.0041666667, 0.0, 0.0,
                   0.0, 0.0354166667, 0.0,
                   0.0, 0.0, 0.0354166667]        # [kg m^2] about the CoM: a uniform bar
                                                  # 0.4 m x 0.1 m x 0.1 m, along load x
    # the load frame has world's axes at q_i; each sensor (tool0, z down) sits 0.15 m from
    # the CoM along the bar and 0.03 m above it
    leader_grasp_xyz: [-0.15, 0.0, 0.03]                           # [m] in the load frame
    leader_grasp_rpy: [3.141592653589793, 0.0, -1.5707963267948966]   # [rad]
    follower_grasp_xyz: [0.15, 0.0, 0.03]                          # [m]
    follower_grasp_rpy: [3.141592653589793, 0.0, 1.5707963267948966]  # [rad]
    leader_initial_q: [0.0, -1.3, 1.9, -2.1707963267948966, -1.5707963267948966, 0.0]
                                                  # [rad] = the leader's q_i
    follower_initial_q_guess: [0.0, -1.3, 1.9, -2.1707963267948966, -1.5707963267948966,
                               0.0]               # [rad] the same pose closes the chain
    leader_sensor_noise_sigma: [0.05, 0.05, 0.05, 0.002, 0.002, 0.002]   # [N, N m]
    follower_sensor_noise_sigma: [0.05, 0.05, 0.05, 0.002, 0.002, 0.002] # [N, N m]
    leader_sensor_bias: [0.4, -0.3, 1.2, 0.02, -0.03, 0.01]    # [N, N m]
    follower_sensor_bias: [-0.5, 0.2, 0.8, -0.01, 0.02, 0.015] # [N, N m]
/**/leader_position_controller:
  ros__parameters:
    q_i: [0.0, -1.3, 1.9, -2.1707963267948966, -1.5707963267948966, 0.0]   # [rad]
    trajectory: excitation            # the default faded sines about q_i
    excitation_duration: 10.0         # [s]
    excitation_ramp: 1.0              # [s]
/**/compensation_supervisor:
  ros__parameters:
    measured_gravity: true            # the wrists' weight fed forward from the lift-off on
    strategy: force_compensation      # none | force_compensation
    error_gain: 200000.0              # [N/(m s)] the default 5e5 (tuned on the PUMA 560s)
                                      # rings here: 13 peaks of eps over 0.2 mm until
                                      # 1.04 s; 2e5: 2, 1e5: 1 (but a 2.0 mm peak)
/**/load_estimator:
  ros__parameters:
    wrench_delay: 0.0                 # [s] the simulator's readings have no latency
    wrench_delay_periods: 0.5         # [1] a held command: the reading goes with the middle of
                                      # its period (docs/strategies.md, Alignment)
    estimate_bias: true               # the sensors were zeroed with the load held
    start_time: 0.6                   # [s] after the fixture let go
    leader_noise_sigma: [0.05, 0.05, 0.05, 0.002, 0.002, 0.002]    # [N, N m]
    follower_noise_sigma: [0.05, 0.05, 0.05, 0.002, 0.002, 0.002]  # [N, N m]
/**:
  ros__parameters:   # the whole cell: every node that declares a key takes it
    follower_arm: ur5
    follower_base_rpy: [0.0, 0.0, 3.141592653589793]   # [rad] facing the leader
    follower_base_xyz: [1.3641498, 0.2183, 0.0]   # [m] twice the CoM's (x, y): symmetric
    gravity: [0.0, 0.0, -9.81]        # [m/s^2]
    leader_arm: ur5                   # example-robot-data ur5_robot.urdf, sensor = tool0
    leader_base_rpy: [0.0, 0.0, 0.0]              # [rad]
    leader_base_xyz: [0.0, 0.0, 0.0]              # [m] in world
