<?xml version="1.0"?>
<!--
  Franka Emika Panda, written for the hybrid_systems project from the public
  modified Denavit-Hartenberg table (Craig: T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1})
  RotZ(q_i) TransZ(d_i)) and limits in /work/shared/reference/franka_panda.md.
  Each joint origin is TransX(a_{i-1}) RotX(alpha_{i-1}) TransZ(d_i), i.e.
  xyz = (a_{i-1}, -d_i sin(alpha_{i-1}), d_i cos(alpha_{i-1})), rpy = (alpha_{i-1}, 0, 0),
  and every joint turns about its own z axis (RotZ and TransZ commute).
  Flange: joint 7 frame translated 0.107 m along z (fixed joint panda_flange_mount).

  Mass and inertia assumptions (the table gives link masses only):
  link masses 4.971, 0.647, 3.229, 3.588, 1.226, 1.667, 0.736 kg (links 1..7, from the
  table). Each link is a uniform box aligned with its link frame that encloses the
  segment from the link origin to the next joint origin (flange for link 7), plus
  8 cm in each direction; for links 1 and 5, whose next joint origin coincides with
  their own, the segment is the one back along the link's -z axis by d_i (0.333 m,
  0.384 m: the column between base and shoulder, the forearm); centre of mass at the segment midpoint; box inertia
  about the centre of mass (always physically valid, NOT the identified inertia).
  Base (panda_link0) 4.0 kg box (assumed; it is welded to the world).
  Drives: gear ratio 100, rotor inertias 1.5e-5 kg m^2 (joints 1-4) and 4e-6 kg m^2
  (joints 5-7), so reflected inertias 0.15 and 0.04 kg m^2 (assumed, not Franka data),
  given the same way as in the YuMi model (drake:rotor_inertia, drake:gear_ratio).
  Effort limits 87 / 12 N m and speed limits from the table.

  Wrist: flange (panda_link8) -> fixed mount (rotated -pi/4 about z, the standard
  hand's orientation) -> F/T sensor body panda_ft_sensor (35 mm thick, 0.1 kg, assumed)
  -> weld `ft_sensor_weld` (the reaction wrench is the sensor reading) -> hand
  `panda_hand` (0.73 kg, assumed). Tool centre point `tcp`: 0.1034 m along the hand
  z axis from the hand base (the standard hand's TCP), so 0.1384 m from the flange
  along its z axis, rotated -pi/4 about it.
  Collision: only the tool tip sphere `tool_tip` (radius 5 mm, lowest point at the TCP
  when the tool points down) and simple link boxes; the arm does not collide with itself.
-->
<robot name="franka_panda" xmlns:drake="http://drake.mit.edu">
  <link name="panda_link0">
    <inertial><origin xyz="0 0 0.1"/><mass value="4.0"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.015"/></inertial>
    <visual><origin xyz="0 0 0.1"/><geometry><box size="0.2 0.2 0.2"/></geometry><material name="panda_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
  </link>
  <link name="panda_link1">
    <inertial><origin xyz="0.000000 0.000000 -0.166500"/><mass value="4.971"/><inertia ixx="7.330941e-02" ixy="0" ixz="0" iyy="7.330941e-02" iyz="0" izz="5.302400e-03"/></inertial>
    <visual><origin xyz="0.000000 0.000000 -0.166500"/><geometry><box size="0.0800 0.0800 0.4130"/></geometry><material name="panda_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="0.000000 0.000000 -0.166500"/><geometry><box size="0.0700 0.0700 0.4030"/></geometry></collision>
  </link>
  <link name="panda_link2">
    <inertial><origin xyz="0.000000 -0.158000 0.000000"/><mass value="0.647"/><inertia ixx="8.800063e-03" ixy="0" ixz="0" iyy="6.901333e-04" iyz="0" izz="8.800063e-03"/></inertial>
    <visual><origin xyz="0.000000 -0.158000 0.000000"/><geometry><box size="0.0800 0.3960 0.0800"/></geometry><material name="panda_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="0.000000 -0.158000 0.000000"/><geometry><box size="0.0700 0.3860 0.0700"/></geometry></collision>
  </link>
  <link name="panda_link3">
    <inertial><origin xyz="0.041250 0.000000 0.000000"/><mass value="3.229"/><inertia ixx="3.444267e-03" ixy="0" ixz="0" iyy="8.827615e-03" iyz="0" izz="8.827615e-03"/></inertial>
    <visual><origin xyz="0.041250 0.000000 0.000000"/><geometry><box size="0.1625 0.0800 0.0800"/></geometry><material name="panda_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="0.041250 0.000000 0.000000"/><geometry><box size="0.1525 0.0700 0.0700"/></geometry></collision>
  </link>
  <link name="panda_link4">
    <inertial><origin xyz="-0.041250 0.192000 0.000000"/><mass value="3.588"/><inertia ixx="6.628710e-02" ixy="0" ixz="0" iyy="9.809069e-03" iyz="0" izz="7.226897e-02"/></inertial>
    <visual><origin xyz="-0.041250 0.192000 0.000000"/><geometry><box size="0.1625 0.4640 0.0800"/></geometry><material name="panda_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="-0.041250 0.192000 0.000000"/><geometry><box size="0.1525 0.4540 0.0700"/></geometry></collision>
  </link>
  <link name="panda_link5">
    <inertial><origin xyz="0.000000 0.000000 -0.192000"/><mass value="1.226"/><inertia ixx="2.264994e-02" ixy="0" ixz="0" iyy="2.264994e-02" iyz="0" izz="1.307733e-03"/></inertial>
    <visual><origin xyz="0.000000 0.000000 -0.192000"/><geometry><box size="0.0800 0.0800 0.4640"/></geometry><material name="panda_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="0.000000 0.000000 -0.192000"/><geometry><box size="0.0700 0.0700 0.4540"/></geometry></collision>
  </link>
  <link name="panda_link6">
    <inertial><origin xyz="0.044000 0.000000 0.000000"/><mass value="1.667"/><inertia ixx="1.778133e-03" ixy="0" ixz="0" iyy="4.809851e-03" iyz="0" izz="4.809851e-03"/></inertial>
    <visual><origin xyz="0.044000 0.000000 0.000000"/><geometry><box size="0.1680 0.0800 0.0800"/></geometry><material name="panda_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="0.044000 0.000000 0.000000"/><geometry><box size="0.1580 0.0700 0.0700"/></geometry></collision>
  </link>
  <link name="panda_link7">
    <inertial><origin xyz="0.000000 0.000000 0.053500"/><mass value="0.736"/><inertia ixx="2.537299e-03" ixy="0" ixz="0" iyy="2.537299e-03" iyz="0" izz="7.850667e-04"/></inertial>
    <visual><origin xyz="0.000000 0.000000 0.053500"/><geometry><box size="0.0800 0.0800 0.1870"/></geometry><material name="panda_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="0.000000 0.000000 0.053500"/><geometry><box size="0.0700 0.0700 0.1770"/></geometry></collision>
  </link>
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/><child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
  </joint>
  <transmission name="panda_joint1_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="panda_joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="panda_joint1_motor"><drake:rotor_inertia value="1.5e-05"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/><child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" velocity="2.175" effort="87"/>
  </joint>
  <transmission name="panda_joint2_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="panda_joint2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="panda_joint2_motor"><drake:rotor_inertia value="1.5e-05"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/><child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
  </joint>
  <transmission name="panda_joint3_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="panda_joint3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="panda_joint3_motor"><drake:rotor_inertia value="1.5e-05"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/><child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" velocity="2.175" effort="87"/>
  </joint>
  <transmission name="panda_joint4_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="panda_joint4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="panda_joint4_motor"><drake:rotor_inertia value="1.5e-05"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/><child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
  </joint>
  <transmission name="panda_joint5_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="panda_joint5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="panda_joint5_motor"><drake:rotor_inertia value="4e-06"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/><child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" velocity="2.61" effort="12"/>
  </joint>
  <transmission name="panda_joint6_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="panda_joint6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="panda_joint6_motor"><drake:rotor_inertia value="4e-06"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/><child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
  </joint>
  <transmission name="panda_joint7_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="panda_joint7"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="panda_joint7_motor"><drake:rotor_inertia value="4e-06"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <link name="panda_link8">
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
  <joint name="panda_flange_mount" type="fixed">
    <parent link="panda_link7"/><child link="panda_link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <link name="panda_ft_sensor">
    <inertial><origin xyz="0 0 0.0175"/><mass value="0.1"/><inertia ixx="4.0e-5" ixy="0" ixz="0" iyy="4.0e-5" iyz="0" izz="5.0e-5"/></inertial>
    <visual><origin xyz="0 0 0.0175"/><geometry><cylinder radius="0.03" length="0.035"/></geometry><material name="sensor_dark"><color rgba="0.2 0.2 0.2 1"/></material></visual>
  </link>
  <joint name="panda_ft_sensor_mount" type="fixed">
    <parent link="panda_link8"/><child link="panda_ft_sensor"/>
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
  </joint>
  <link name="panda_hand">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.73"/><inertia ixx="2.5e-3" ixy="0" ixz="0" iyy="6.0e-4" iyz="0" izz="2.6e-3"/></inertial>
    <visual><origin xyz="0 0 0.03"/><geometry><box size="0.05 0.2 0.06"/></geometry><material name="hand_grey"><color rgba="0.4 0.4 0.45 1"/></material></visual>
    <visual><origin xyz="0 0.01 0.0804"/><geometry><box size="0.02 0.006 0.04"/></geometry><material name="finger_grey"><color rgba="0.3 0.3 0.3 1"/></material></visual>
    <visual><origin xyz="0 -0.01 0.0804"/><geometry><box size="0.02 0.006 0.04"/></geometry><material name="finger_grey"><color rgba="0.3 0.3 0.3 1"/></material></visual>
    <visual><origin xyz="0 0 0.0984"/><geometry><sphere radius="0.005"/></geometry><material name="tip_red"><color rgba="0.8 0.1 0.1 1"/></material></visual>
    <collision name="tool_tip"><origin xyz="0 0 0.0984"/><geometry><sphere radius="0.005"/></geometry></collision>
  </link>
  <joint name="ft_sensor_weld" type="fixed">
    <parent link="panda_ft_sensor"/><child link="panda_hand"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
  </joint>
  <frame name="tcp" link="panda_hand" xyz="0 0 0.1034" rpy="0 0 0"/>
  <drake:collision_filter_group name="franka_panda">
    <drake:member link="panda_link0"/>
    <drake:member link="panda_link1"/>
    <drake:member link="panda_link2"/>
    <drake:member link="panda_link3"/>
    <drake:member link="panda_link4"/>
    <drake:member link="panda_link5"/>
    <drake:member link="panda_link6"/>
    <drake:member link="panda_link7"/>
    <drake:member link="panda_link8"/>
    <drake:member link="panda_ft_sensor"/>
    <drake:member link="panda_hand"/>
    <drake:ignored_collision_filter_group name="franka_panda"/>
  </drake:collision_filter_group>
</robot>
