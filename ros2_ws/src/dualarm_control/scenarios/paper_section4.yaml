# The seed paper's Section 4 set-up, closed-loop: two PUMA 560s carry an 8 kg load along the
# trajectory of Eqs. 47-50, gravity neglected, the leader's joint 6 limited to 3 N m,
# delta = 0.004 in = 1.016e-4 m. Parameters not listed keep their defaults
# (config/plant_simulator.yaml of dualarm_sim and the nodes' descriptions).
#
# The load: the paper gives only its mass (Fig. 9 is not reproducible from the text). This
# one is a flat 1.6 m x 1.6 m panel held at two points of one edge, 0.5 m apart; its centre
# of mass lies 0.75 m ahead of and 0.7 m beside the leader's wrist, so that carrying it
# along the paper's path asks the leader's joint 6 for up to 3.6 N m (more than its 3 N m)
# while a 2 kg panel needs 0.8 N m.
/**/plant_simulator:
  ros__parameters:
    duration: 3.9                     # [s] the joints reach q_f at 3.963 s (a velocity step)
    load_mass: 8.0                    # [kg]
    load_inertia: [1.7066666666666668, 0.0, 0.0,
                   0.0, 1.7066666666666668, 0.0,
                   0.0, 0.0, 3.4133333333333336]   # [kg m^2] m a^2/12, m a^2/6, a = 1.6 m
    leader_grasp_xyz: [-0.75, 0.7, 0.0]            # [m] in the load frame (its CoM)
    leader_grasp_rpy: [0.0, 0.0, 0.0]              # [rad]
    follower_grasp_xyz: [-0.25, 0.7, 0.0]          # [m]
    follower_grasp_rpy: [0.0, -1.5707963267948966, 0.0]   # [rad] sensor z along -x
/**/leader_position_controller:
  ros__parameters:
    trajectory: paper_printed         # Eqs. 47-50 as printed (ends before their stop)
/**/compensation_supervisor:
  ros__parameters:
    strategy: force_compensation      # none | force_compensation
    direction: saturation             # saturation | paper (Eqs. 42-46 as printed)
/**/load_estimator:
  ros__parameters:
    wrench_delay: 0.0                 # [s] the simulator's readings have no latency
    wrench_delay_periods: 0.5         # [1] a held command: the reading goes with the middle of
                                      # its period (docs/strategies.md, Alignment)
/**:
  ros__parameters:   # the whole cell: every node that declares a key takes it
    gravity: [0.0, 0.0, 0.0]          # [m/s^2] neglected, as in the paper
    leader_torque_limits: [97.6, 186.4, 89.4, 24.2, 20.1, 3.0]   # [N m] joint 6: 3 N m
    position_error_bound: 1.016e-4    # [m] delta = 0.004 in
