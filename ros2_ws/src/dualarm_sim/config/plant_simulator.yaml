# Parameters of plant_simulator: the default cell (two PUMA 560s, the paper's 8 kg load,
# gravity on). Every parameter and its unit: `plant_simulator --ros-args` descriptions, or
# dualarm_sim/simulator_parameters.py (the specs), or scenarios/README.md (the key tables).
/**/plant_simulator:
  ros__parameters:
    clock_mode: lockstep              # lockstep | realtime
    dt: 0.001                         # [s] integration and control period
    autostart: true                   # false: wait for the /sim/start service
    duration: 0.0                     # [s] stop stepping after this sim time; 0: never
    seed: 0                           # [1] sensor noise seed
    leader_arm: puma560               # puma560 | ur5 | panda | path to a URDF
    follower_arm: puma560
    leader_base_xyz: [0.0, 0.0, 0.0]              # [m] in world
    leader_base_rpy: [0.0, 0.0, 0.0]              # [rad]
    follower_base_xyz: [0.8, 0.0, 0.3]            # [m] on a 0.3 m pedestal beside the leader
    follower_base_rpy: [0.0, 0.0, 0.0]            # [rad]
    load_mass: 8.0                                # [kg] the paper's Section 4 load
    load_inertia: [0.02, 0.0, 0.0, 0.0, 0.17, 0.0, 0.0, 0.0, 0.17]  # [kg m^2] about the CoM
    leader_grasp_xyz: [-0.25, 0.0, 0.0]           # [m] leader sensor in the load frame
    leader_grasp_rpy: [0.0, 0.0, 0.0]             # [rad]
    follower_grasp_xyz: [0.25, 0.0, 0.0]          # [m] follower sensor in the load frame
    follower_grasp_rpy: [0.0, -1.5707963267948966, 0.0]  # [rad] from the side: sensor z = -x
    follower_initial_q_guess: [1.5707963267948966, -1.2915436464758039, 3.6651914291880923,
                               1.5707963267948966, 1.5707963267948966, 0.7504915783575616]
                                                  # [rad] (90, -74, 210, 90, 90, 43 deg)
    gravity: [0.0, 0.0, -9.81]                    # [m/s^2] zeros: off (paper Section 4)
    friction: false                               # joint friction from the drive data
    baumgarte_omega: 300.0                        # [rad/s] closure drift correction
    leader_initial_q: [-1.5707963267948966, -1.5707963267948966, 0.0, 0.0,
                       1.5707963267948966, 1.5707963267948966]   # [rad] q_i of Eq. 47
    leader_sensor_noise_sigma: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]    # [N, N m] per axis
    leader_sensor_bias: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]           # [N, N m]
    leader_sensor_cutoff_hz: 0.0                                 # [Hz] 0: no low-pass
    follower_sensor_noise_sigma: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # [N, N m]
    follower_sensor_bias: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]         # [N, N m]
    follower_sensor_cutoff_hz: 0.0                               # [Hz]
    command_timeout: 0.1              # [s] realtime: older commands -> drives hold
    lockstep_timeout: 2.0             # [s] lockstep: wall wait for a command -> drives hold
    hold_mode: position               # position | brake
    hold_kp: 2000.0                   # [N m/rad]
    hold_kd: 50.0                     # [N m s/rad]
