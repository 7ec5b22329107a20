# PUMA 560 drive data and poses that a URDF has no field for. Read by
# dualarm_control.arm_model.ArmModel.puma560(); the geometry and link inertias are in
# puma560.urdf beside this file. Joint order: joint_1 ... joint_6. SI units, joint side
# unless the key says motor side.
#
# Sources:
#   [AKB86] Armstrong, Khatib, Burdick, "The Explicit Dynamic Model and Inertial Parameters
#           of the PUMA 560 Arm", ICRA 1986 (as tabulated in Corke's mdl_puma560akb).
#   [CA94]  Corke, Armstrong-Helouvry, "A Search for Consensus Among Model Parameters
#           Reported for the PUMA 560 Robot", ICRA 1994 (as tabulated in Corke's mdl_puma560).
#   [SEC]   secondary sources quoted in shared/puma560.md.
#   [KZ]    the seed paper, Eq. 47.
arm: puma560
urdf: puma560.urdf
joint_names: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]

# Motor rotor inertia Jm [kg m^2], motor side [AKB86].
motor_inertia: [291.0e-6, 409.0e-6, 299.0e-6, 35.0e-6, 35.0e-6, 35.0e-6]
# Gear ratio G (motor angle / joint angle) [1], signed [AKB86].
gear_ratio: [-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686]
# The joint-side armature is G^2 Jm [kg m^2]; arm_model computes it from the two lines above
# and hands it to pinocchio as model.armature.

# Maximum joint torque [N m], joint side [SEC]. Also the effort limits of puma560.urdf.
max_torque: [97.6, 186.4, 89.4, 24.2, 20.1, 21.3]

# Friction, motor side [CA94]; AKB86 give none. [CA94] tabulates them for the standard-DH
# model, whose joints 2 and 3 turn the other way: the asymmetric Coulomb pair is given
# as (positive, negative) motor direction. For the simulator only (an option), never for a
# controller's nominal model.
viscous_friction_motor: [1.48e-3, 0.817e-3, 1.38e-3, 71.2e-6, 82.6e-6, 36.7e-6]   # [N m s/rad]
coulomb_friction_motor:                                                           # [N m]
  - [0.395, -0.435]
  - [0.126, -0.071]
  - [0.132, -0.105]
  - [11.2e-3, -16.9e-3]
  - [9.26e-3, -14.5e-3]
  - [3.96e-3, -10.5e-3]

# Joint position limits [rad]: in puma560.urdf (see its header for the source).

# Poses of the seed paper, Eq. 47 [deg], Craig sign convention.
poses_deg:
  q_i: [-90.0, -90.0, 0.0, 0.0, 90.0, 90.0]   # initial pose of the leader
  q_f: [0.0, -90.0, 90.0, 0.0, 0.0, 0.0]      # approximate final pose: upright "ready" pose
  zero: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
