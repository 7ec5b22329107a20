<?xml version="1.0"?>
<!--
  Unimation PUMA 560, kinematics and link inertias of Armstrong, Khatib and Burdick (1986),
  "The Explicit Dynamic Model and Inertial Parameters of the PUMA 560 Arm", in the modified
  Denavit-Hartenberg convention and sign convention of Craig (the AKB / Craig / Lee set, as
  in Corke's mdl_puma560akb). The parameter table and its pitfalls are in shared/puma560.md.

  Each link frame is MDH frame j. The joint from link j-1 to link j is
      T_{j-1,j} = RotX(alpha_{j-1}) TransX(a_{j-1}) RotZ(q_j) TransZ(d_j)
                = TransX(a_{j-1}) RotX(alpha_{j-1}) TransZ(d_j) RotZ(q_j),
  so its URDF origin is xyz = (a_{j-1}, -d_j sin(alpha_{j-1}), d_j cos(alpha_{j-1})),
  rpy = (alpha_{j-1}, 0, 0), and it turns about its own z axis.

    j  a_{j-1} [m]  alpha_{j-1}  d_j [m]
    1  0             0            0
    2  0           -90 deg        0.2435
    3  0.4318        0           -0.0934
    4 -0.0203      +90 deg        0.4331
    5  0           -90 deg        0
    6  0           +90 deg        0

  Inertias: mass, centre of mass r in frame j, and the principal moments about the centre of
  mass in the axes of frame j (AKB 1986 Table; products of inertia zero). Link 1 has zero mass
  and only its rotor-like inertia about z (AKB give no mass for it; pinocchio accepts that).

  Joint limits: the usual quoted ranges (deg) +-160, -45..225, -225..45, -110..170, +-100,
  +-266 in the standard-DH sense, with the signs of joints 2 and 3 flipped for the Craig
  sense (shared/puma560.md): joint 2 -225..45, joint 3 -45..225.
  Efforts: the maximum joint-side torques widely used with this model (secondary sources,
  shared/puma560.md): 97.6, 186.4, 89.4, 24.2, 20.1, 21.3 N m.
  Velocities: no source in AKB 1986; 3.0 rad/s is a nominal bound (URDF requires one), not
  enforced by this project's controllers or simulator.

  Motor inertia, gear ratios (hence the armature G^2 Jm) and friction are not URDF fields:
  they are in puma560.yaml beside this file.

  Extra frames (fixed, massless): ft_sensor, the wrist force/torque sensor, and tool0, the
  end effector, both at the origin of MDH frame 6 with its axes (the seed paper's end
  effector; grasp offsets belong to the cell configuration, not to the arm).
  The base is MDH frame 0 (no pedestal: a pedestal shifts positions, not torques).
-->
<robot name="puma560">
  <link name="base_link"/>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0" ixz="0" iyy="0.0" iyz="0" izz="0.35"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.068 0.006 -0.016" rpy="0 0 0"/>
      <mass value="17.4"/>
      <inertia ixx="0.13" ixy="0" ixz="0" iyy="0.524" iyz="0" izz="0.539"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0 -0.070 0.014" rpy="0 0 0"/>
      <mass value="4.8"/>
      <inertia ixx="0.066" ixy="0" ixz="0" iyy="0.0125" iyz="0" izz="0.066"/>
    </inertial>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 -0.019" rpy="0 0 0"/>
      <mass value="0.82"/>
      <inertia ixx="1.8e-3" ixy="0" ixz="0" iyy="1.8e-3" iyz="0" izz="1.3e-3"/>
    </inertial>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.34"/>
      <inertia ixx="0.3e-3" ixy="0" ixz="0" iyy="0.3e-3" iyz="0" izz="0.4e-3"/>
    </inertial>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.032" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.15e-3" ixy="0" ixz="0" iyy="0.15e-3" iyz="0" izz="0.04e-3"/>
    </inertial>
  </link>
  <link name="ft_sensor"/>
  <link name="tool0"/>

  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.792526803" upper="2.792526803" effort="97.6" velocity="3.0"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0.2435 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.926990817" upper="0.785398163" effort="186.4" velocity="3.0"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4318 0 -0.0934" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.785398163" upper="3.926990817" effort="89.4" velocity="3.0"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="-0.0203 -0.4331 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.919862177" upper="2.967059728" effort="24.2" velocity="3.0"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.745329252" upper="1.745329252" effort="20.1" velocity="3.0"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.642575810" upper="4.642575810" effort="21.3" velocity="3.0"/>
  </joint>
  <joint name="ft_sensor_joint" type="fixed">
    <parent link="link6"/>
    <child link="ft_sensor"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="tool0_joint" type="fixed">
    <parent link="ft_sensor"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
