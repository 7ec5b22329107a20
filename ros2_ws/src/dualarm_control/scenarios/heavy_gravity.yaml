# The default cell with gravity on and the published torque limits: two PUMA 560s hold an
# 8 kg bar (0.5 m between the grasps, centre of mass between them) along the paper's
# path (decelerating into its bounds). The bar starts on a fixture that hands its weight
# over within 0.5 s, as a cell meets its load (before, its whole weight came on the arms as
# a step at t = 0). The follower holds on with zero desired wrench, so the leader carries the
# whole weight, which its own model does not know: alone (strategy none) its position error
# grows to millimetres and its wrist joints approach their limits; Strategy 2 with the
# wrists' measured weight fed forward (measured_gravity) keeps eps within 3 delta. The load
# case of the fault tests.
/**/plant_simulator:
  ros__parameters:
    duration: 3.9                     # [s]
    load_mass: 8.0                    # [kg]
    load_lift_time: 0.5               # [s] the fixture lets go within this
/**/leader_position_controller:
  ros__parameters:
    trajectory: paper
/**/compensation_supervisor:
  ros__parameters:
    measured_gravity: true            # the wrists' weight fed forward from the lift-off on
    strategy: force_compensation
/**/load_estimator:
  ros__parameters:
    wrench_delay: 0.0                 # [s] the simulator's readings have no latency
    wrench_delay_periods: 0.5         # [1] a held command: the reading goes with the middle of
                                      # its period (docs/strategies.md, Alignment)
    start_time: 0.6                   # [s] after the fixture let go
/**:
  ros__parameters:   # the whole cell: every node that declares a key takes it
    gravity: [0.0, 0.0, -9.81]        # [m/s^2]
