# Strategy 1 with gravity: two PUMA 560s lift an 8 kg bar off a fixture and carry it along
# the paper's path (Eqs. 47-48, decelerating into the bounds of Eq. 47: at rest at 5.6 s),
# identifying it as they go. The fixture holds
# the bar's weight at first and hands it over within 0.5 s (no step of m g at t = 0); the
# estimator starts at 0.6 s, once the arms alone hold the bar. The leader's joint 5 is
# limited to 19 N m (the PUMA's 20.1 N m less 5 %), as the paper limits joint 6 in its
# Section 4: carried by the leader alone (strategy none) the bar takes it past that limit as
# the path nears its end (from about 4.1 s); shared by Strategy 1 it stays below.
/**/plant_simulator:
  ros__parameters:
    duration: 6.0                     # [s] the path ends at rest at 5.6 s
    load_mass: 8.0                    # [kg]
    load_lift_time: 0.5               # [s] the fixture lets go within this
/**/leader_position_controller:
  ros__parameters:
    trajectory: paper
/**/compensation_supervisor:
  ros__parameters:
    measured_gravity: true            # the wrists' weight fed forward from the lift-off on
    strategy: load_estimation         # none | force_compensation | load_estimation
/**/load_estimator:
  ros__parameters:
    wrench_delay: 0.0                 # [s] the simulator's readings have no latency
    wrench_delay_periods: 0.5         # [1] a held command: the reading goes with the middle of
                                      # its period (docs/strategies.md, Alignment)
    start_time: 0.6                   # [s] after the fixture let go
/**:
  ros__parameters:   # the whole cell: every node that declares a key takes it
    gravity: [0.0, 0.0, -9.81]        # [m/s^2]
    leader_torque_limits: [97.6, 186.4, 89.4, 24.2, 19.0, 21.3]   # [N m]
