# Strategy 1's first half, fast: identify the load with a designed excitation. The cell,
# load and sensors of estimation.yaml (two PUMA 560s, the 4 kg bar, sensor noise sigma
# 0.05 N, 0.002 N m at 1 kHz, offsets estimated too); the leader runs trajectory fourier,
# the package's stored Fourier path (config/fourier_excitation.yaml, made by
# scripts/design_excitation.py for the information on the load over the first 0.5 s and
# 1 s within both arms' limits), 10 periods of 1 s. docs/identification.md compares the two.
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
    trajectory: fourier               # the stored design about q_i
    fourier_duration: 10.0            # [s] 10 periods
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
