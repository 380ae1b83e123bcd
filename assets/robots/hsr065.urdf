<?xml version="1.0"?>
<!--
  DENSO HSR065A1-N32: a SCARA, joints revolute, revolute, prismatic,
  revolute (issue 32's arm with a prismatic joint, a maker's figures).

  Source of the kinematics, written here by hand (not copied): DENSO WAVE
  INCORPORATED's ROS 2 description, repository DENSORobot/denso_robot_ros2,
  files denso_robot_descriptions/robots/hsr065a1_n32/urdf/
  denso_robot_kinematics.xacro and denso_robot_joint_limits.xacro (commit
  6f676a0fc1f0a2cdc93e1d88e9903ca58e1131eb):
    joint_1 revolute about z at the base origin, -2.268928 ... 2.268928 rad (±130°);
    joint_2 revolute about z, 0.375 m along x from joint_1 (arm 1),
            -2.617994 ... 2.617994 rad (±150°);
    joint_3 prismatic along z (the spline shaft), -0.1 ... 0.22 m (320 mm stroke);
    joint_4 revolute about z on the shaft, 0.275 m along x from joint_2
            (arm 2; DENSO's file puts joint_3's frame at -0.375 m and
            joint_4's at +0.65 m from it, the same place), -6.283185 ... 6.283185 rad.
  Every axis is parallel to the base's z: the published reach is
  0.375 + 0.275 = 0.65 m.

  Here joint_3's frame sits on the shaft (where joint_4 is), not back at
  joint_1's axis as in DENSO's file: where a prismatic axis runs is no
  kinematic figure (a translation commutes with the travel), it only
  places the shaft's collision shape.

  NOT from the maker's figures: the heights and the masses. DENSO's
  kinematic description keeps every frame in the base's plane (the arm's
  height is in its meshes, which are not read here) and its inertials are
  1 kg placeholders; the collision boxes below are stand-in envelopes sized
  by the published arm lengths, and with no <inertial> wirecal gives each
  link a solid box of its envelope at water's density (it says so when it
  reads the file). Mount it with your base frame and give your masses.
-->
<robot name="hsr065">
  <link name="base_link">
    <collision><origin xyz="0 0 -0.2" rpy="0 0 0"/><geometry><cylinder radius="0.09" length="0.35"/></geometry></collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/><child link="J1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.268928" upper="2.268928" effort="1" velocity="3.086"/>
  </joint>
  <link name="J1">
    <collision><origin xyz="0.1875 0 0" rpy="0 0 0"/><geometry><box size="0.5 0.12 0.08"/></geometry></collision>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="J1"/><child link="J2"/>
    <origin xyz="0.375 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.617994" upper="2.617994" effort="1" velocity="5.414"/>
  </joint>
  <link name="J2">
    <collision><origin xyz="0.1375 0 0.08" rpy="0 0 0"/><geometry><box size="0.38 0.1 0.07"/></geometry></collision>
  </link>
  <joint name="joint_3" type="prismatic">
    <parent link="J2"/><child link="J3"/>
    <origin xyz="0.275 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.1" upper="0.22" effort="1" velocity="1.9"/>
  </joint>
  <link name="J3">
    <collision><origin xyz="0 0 0.18" rpy="0 0 0"/><geometry><cylinder radius="0.01" length="0.32"/></geometry></collision>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="J3"/><child link="J4"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185" upper="6.283185" effort="1" velocity="25.3"/>
  </joint>
  <link name="J4">
    <collision><origin xyz="0 0 0.01" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.02"/></geometry></collision>
  </link>
</robot>
