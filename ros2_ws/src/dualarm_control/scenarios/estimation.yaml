# Strategy 1's first half: identify the load. The default cell (two PUMA 560s, a bar held at
# two points 0.5 m apart, gravity on) with a 4 kg bar (the rated payload of one PUMA 560, so
# that the leader carries it alone within its limits), wrist sensors with the noise of a
# real F/T sensor at 1 kHz (sigma 0.05 N, 0.002 N m per axis) and zeroed with the load
# already held (a constant offset each). The leader runs the excitation trajectory (one
# faded sine per joint about q_i, 10 s); load_estimator identifies the 10 parameters and the
# sensors' combined offset.
/**/plant_simulator:
  ros__parameters:
    duration: 10.0                    # [s] the excitation
    load_mass: 4.0                    # [kg]
    load_inertia: [0.01, 0.0, 0.0, 0.0, 0.085, 0.0, 0.0, 0.0, 0.085]   # [kg m^2] about CoM
    leader_sensor_noise_sigma: [0.05, 0.05, 0.05, 0.002, 0.002, 0.002]   # [N, N m]
    follower_sensor_noise_sigma: [0.05, 0.05, 0.05, 0.002, 0.002, 0.002] # [N, N m]
    leader_sensor_bias: [0.4, -0.3, 1.2, 0.02, -0.03, 0.01]    # [N, N m]
    follower_sensor_bias: [-0.5, 0.2, 0.8, -0.01, 0.02, 0.015] # [N, N m]
/**/leader_position_controller:
  ros__parameters:
    trajectory: excitation            # faded sines about q_i
    # [rad] small enough that both arms keep 3 deg inside their joint limits (q_i has the
    # leader's and the follower's joint 5 10 deg from theirs, and leader joints 1 and 6 swing
    # the follower's joint 3 most): the defaults left them 7-18 deg past, a protective stop
    excitation_amplitudes: [0.02, 0.1, 0.15, 0.1, 0.12, 0.05]
    excitation_duration: 10.0         # [s]
    excitation_ramp: 1.0              # [s]
/**/compensation_supervisor:
  ros__parameters:
    strategy: force_compensation
/**/load_estimator:
  ros__parameters:
    wrench_delay: 0.0                 # [s] the simulator's readings have no latency
    wrench_delay_periods: 0.5         # [1] a held command: the reading goes with the middle of
                                      # its period (docs/strategies.md, Alignment)
    estimate_bias: true               # the sensors were zeroed with the load held
    leader_noise_sigma: [0.05, 0.05, 0.05, 0.002, 0.002, 0.002]    # [N, N m]
    follower_noise_sigma: [0.05, 0.05, 0.05, 0.002, 0.002, 0.002]  # [N, N m]
    publish_period: 0.1               # [s] of data time
/**:
  ros__parameters:   # the whole cell: every node that declares a key takes it
    gravity: [0.0, 0.0, -9.81]        # [m/s^2]
