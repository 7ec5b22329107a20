# The default cell with gravity on and the published torque limits: two PUMA 560s hold an
# 8 kg bar (0.5 m between the grasps, centre of mass between them) along the paper's
# trajectory. The follower holds on with zero desired wrench, so the leader carries the
# whole weight, which its own model does not know: its position error grows to millimetres
# and its wrist joints approach or pass their limits. The load case of the fault tests.
plant_simulator:
  ros__parameters:
    duration: 3.9                     # [s]
    gravity: [0.0, 0.0, -9.81]        # [m/s^2]
    load_mass: 8.0                    # [kg]
leader_position_controller:
  ros__parameters:
    gravity: [0.0, 0.0, -9.81]        # [m/s^2] its own model's gravity (no load in it)
    trajectory: paper
follower_force_controller:
  ros__parameters:
    gravity: [0.0, 0.0, -9.81]        # [m/s^2]
compensation_supervisor:
  ros__parameters:
    leader_gravity: [0.0, 0.0, -9.81] # [m/s^2]
    strategy: force_compensation
load_estimator:
  ros__parameters:
    gravity: [0.0, 0.0, -9.81]        # [m/s^2]
    wrench_delay: 0.001               # [s] the simulator's reading: its last physics step (dt)
