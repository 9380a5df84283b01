<?xml version="1.0"?>
<!--
  ABB YuMi (IRB 14000) right arm, written for the hybrid_systems project from the
  public kinematic figures (joint origins, axes, limits) of the open ROS descriptions.
  Chain order j1 j2 j7 j3 j4 j5 j6; every joint turns about its own frame z axis.

  Mass and inertia assumptions (the public descriptions carry 2 kg / 0.1 kg m^2
  placeholders, far too heavy): link masses 1.2, 1.0, 0.8, 0.7, 0.55, 0.4, 0.2 kg
  (links 1..7; 4.85 kg arm, consistent with a 38 kg two-arm robot whose body carries
  most of the mass). Each link is a uniform box that encloses the segment from the
  link origin to its child joint, 6 cm thick, with the centre of mass at the segment
  midpoint; its inertia is the box inertia, which is always physically valid.
  Gripper 0.25 kg (payload 0.5 kg including gripper), F/T sensor 0.04 kg.
  Drives: harmonic gears of ratio 100, rotor inertias 1.2e-5 (j1, j2), 8e-6 (j7, j3),
  4e-6 (j4), 2e-6 (j5, j6) kg m^2, so reflected inertias of 0.12 .. 0.02 kg m^2;
  torque limits 42, 42, 24, 24, 12, 8, 8 N m (assumed, not ABB data).

  Wrist: flange (link 7) -> fixed mount -> F/T sensor body -> weld `ft_sensor_weld`
  -> gripper. The reaction wrench of the weld is the sensor reading.
  Tool centre point `tcp`: on the gripper z axis, 0.13 m from the flange
  (0.0274 flange->sensor + 0.006 sensor->gripper + 0.0966 gripper->tcp).
  Collision: only the tool tip sphere (radius 5 mm, lowest point at the TCP when
  the tool points down) and simple link boxes; the arm does not collide with itself.
-->
<robot name="yumi_right_arm" xmlns:drake="http://drake.mit.edu">
  <link name="yumi_body">
    <inertial><origin xyz="0 0 0.2"/><mass value="25.0"/><inertia ixx="1.0" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="0.6"/></inertial>
    <visual><origin xyz="0 0 0.2"/><geometry><box size="0.3 0.3 0.4"/></geometry><material name="body_grey"><color rgba="0.75 0.75 0.75 1"/></material></visual>
  </link>
  <link name="yumi_link_1_r">
    <inertial><origin xyz="0.01500 0.00000 0.05000"/><mass value="1.2"/><inertia ixx="2.920000e-03" ixy="0" ixz="0" iyy="3.370000e-03" iyz="0" izz="1.170000e-03"/></inertial>
    <visual><origin xyz="0.01500 0.00000 0.05000"/><geometry><box size="0.0900 0.0600 0.1600"/></geometry><material name="arm_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="0.01500 0.00000 0.05000"/><geometry><box size="0.0800 0.0500 0.1500"/></geometry></collision>
  </link>
  <link name="yumi_link_2_r">
    <inertial><origin xyz="-0.01500 0.08642 0.00000"/><mass value="1.0"/><inertia ixx="4.817484e-03" ixy="0" ixz="0" iyy="9.750000e-04" iyz="0" izz="5.192484e-03"/></inertial>
    <visual><origin xyz="-0.01500 0.08642 0.00000"/><geometry><box size="0.0900 0.2328 0.0600"/></geometry><material name="arm_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="-0.01500 0.08642 0.00000"/><geometry><box size="0.0800 0.2228 0.0500"/></geometry></collision>
  </link>
  <link name="yumi_link_3_r">
    <inertial><origin xyz="-0.02094 0.00000 0.03936"/><mass value="0.8"/><inertia ixx="1.523068e-03" ixy="0" ixz="0" iyy="1.975036e-03" iyz="0" izz="9.319690e-04"/></inertial>
    <visual><origin xyz="-0.02094 0.00000 0.03936"/><geometry><box size="0.1019 0.0600 0.1387"/></geometry><material name="arm_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="-0.02094 0.00000 0.03936"/><geometry><box size="0.0919 0.0500 0.1287"/></geometry></collision>
  </link>
  <link name="yumi_link_4_r">
    <inertial><origin xyz="0.02025 0.08231 0.00000"/><mass value="0.7"/><inertia ixx="3.152896e-03" ixy="0" ixz="0" iyy="7.991812e-04" iyz="0" izz="3.532078e-03"/></inertial>
    <visual><origin xyz="0.02025 0.08231 0.00000"/><geometry><box size="0.1005 0.2246 0.0600"/></geometry><material name="arm_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="0.02025 0.08231 0.00000"/><geometry><box size="0.0905 0.2146 0.0500"/></geometry></collision>
  </link>
  <link name="yumi_link_5_r">
    <inertial><origin xyz="-0.01350 0.00000 0.05019"/><mass value="0.55"/><inertia ixx="1.344060e-03" ixy="0" ixz="0" iyy="1.525973e-03" iyz="0" izz="5.119125e-04"/></inertial>
    <visual><origin xyz="-0.01350 0.00000 0.05019"/><geometry><box size="0.0870 0.0600 0.1604"/></geometry><material name="arm_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="-0.01350 0.00000 0.05019"/><geometry><box size="0.0770 0.0500 0.1504"/></geometry></collision>
  </link>
  <link name="yumi_link_6_r">
    <inertial><origin xyz="0.01350 0.01450 0.00000"/><mass value="0.4"/><inertia ixx="3.840333e-04" ixy="0" ixz="0" iyy="3.723000e-04" iyz="0" izz="5.163333e-04"/></inertial>
    <visual><origin xyz="0.01350 0.01450 0.00000"/><geometry><box size="0.0870 0.0890 0.0600"/></geometry><material name="arm_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="0.01350 0.01450 0.00000"/><geometry><box size="0.0770 0.0790 0.0500"/></geometry></collision>
  </link>
  <link name="yumi_link_7_r">
    <inertial><origin xyz="0.00000 0.00000 0.01370"/><mass value="0.2"/><inertia ixx="1.873127e-04" ixy="0" ixz="0" iyy="1.873127e-04" iyz="0" izz="1.200000e-04"/></inertial>
    <visual><origin xyz="0.00000 0.00000 0.01370"/><geometry><box size="0.0600 0.0600 0.0874"/></geometry><material name="arm_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="0.00000 0.00000 0.01370"/><geometry><box size="0.0500 0.0500 0.0774"/></geometry></collision>
  </link>
  <joint name="yumi_joint_1_r" type="revolute">
    <parent link="yumi_body"/><child link="yumi_link_1_r"/>
    <origin xyz="0.05355 -0.0725 0.41492" rpy="-0.9795 -0.5682 -2.3155"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.94088" upper="2.94088" velocity="3.1416" effort="42"/>
  </joint>
  <transmission name="yumi_joint_1_r_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="yumi_joint_1_r"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="yumi_joint_1_r_motor"><drake:rotor_inertia value="1.2e-05"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <joint name="yumi_joint_2_r" type="revolute">
    <parent link="yumi_link_1_r"/><child link="yumi_link_2_r"/>
    <origin xyz="0.03 0.0 0.1" rpy="1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.50455" upper="0.75922" velocity="3.1416" effort="42"/>
  </joint>
  <transmission name="yumi_joint_2_r_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="yumi_joint_2_r"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="yumi_joint_2_r_motor"><drake:rotor_inertia value="1.2e-05"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <joint name="yumi_joint_7_r" type="revolute">
    <parent link="yumi_link_2_r"/><child link="yumi_link_3_r"/>
    <origin xyz="-0.03 0.17283 0.0" rpy="-1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.94088" upper="2.94088" velocity="3.1416" effort="24"/>
  </joint>
  <transmission name="yumi_joint_7_r_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="yumi_joint_7_r"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="yumi_joint_7_r_motor"><drake:rotor_inertia value="8e-06"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <joint name="yumi_joint_3_r" type="revolute">
    <parent link="yumi_link_3_r"/><child link="yumi_link_4_r"/>
    <origin xyz="-0.04188 0.0 0.07873" rpy="1.5708 -1.5708 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.15548" upper="1.39626" velocity="3.1416" effort="24"/>
  </joint>
  <transmission name="yumi_joint_3_r_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="yumi_joint_3_r"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="yumi_joint_3_r_motor"><drake:rotor_inertia value="8e-06"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <joint name="yumi_joint_4_r" type="revolute">
    <parent link="yumi_link_4_r"/><child link="yumi_link_5_r"/>
    <origin xyz="0.0405 0.16461 0.0" rpy="-1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-5.06145" upper="5.06145" velocity="6.9813" effort="12"/>
  </joint>
  <transmission name="yumi_joint_4_r_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="yumi_joint_4_r"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="yumi_joint_4_r_motor"><drake:rotor_inertia value="4e-06"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <joint name="yumi_joint_5_r" type="revolute">
    <parent link="yumi_link_5_r"/><child link="yumi_link_6_r"/>
    <origin xyz="-0.027 0 0.10039" rpy="1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.53589" upper="2.40855" velocity="6.9813" effort="8"/>
  </joint>
  <transmission name="yumi_joint_5_r_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="yumi_joint_5_r"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="yumi_joint_5_r_motor"><drake:rotor_inertia value="2e-06"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <joint name="yumi_joint_6_r" type="revolute">
    <parent link="yumi_link_6_r"/><child link="yumi_link_7_r"/>
    <origin xyz="0.027 0.029 0.0" rpy="-1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.9968" upper="3.9968" velocity="6.9813" effort="8"/>
  </joint>
  <transmission name="yumi_joint_6_r_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="yumi_joint_6_r"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="yumi_joint_6_r_motor"><drake:rotor_inertia value="2e-06"/><drake:gear_ratio value="100"/></actuator>
  </transmission>
  <link name="ft_sensor_r">
    <inertial><origin xyz="0 0 0.003"/><mass value="0.04"/><inertia ixx="1.2e-5" ixy="0" ixz="0" iyy="1.2e-5" iyz="0" izz="2.0e-5"/></inertial>
    <visual><origin xyz="0 0 0.003"/><geometry><cylinder radius="0.022" length="0.006"/></geometry><material name="sensor_dark"><color rgba="0.2 0.2 0.2 1"/></material></visual>
  </link>
  <joint name="ft_sensor_mount" type="fixed">
    <parent link="yumi_link_7_r"/><child link="ft_sensor_r"/>
    <origin xyz="0 0 0.0274" rpy="0 0 3.141592653589793"/>
  </joint>
  <link name="gripper_r">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.25"/><inertia ixx="2.0e-4" ixy="0" ixz="0" iyy="2.4e-4" iyz="0" izz="1.2e-4"/></inertial>
    <visual><origin xyz="0 0 0.03"/><geometry><box size="0.08 0.05 0.06"/></geometry><material name="gripper_grey"><color rgba="0.4 0.4 0.45 1"/></material></visual>
    <visual><origin xyz="0.008 0 0.0768"/><geometry><box size="0.006 0.02 0.034"/></geometry><material name="finger_grey"><color rgba="0.3 0.3 0.3 1"/></material></visual>
    <visual><origin xyz="-0.008 0 0.0768"/><geometry><box size="0.006 0.02 0.034"/></geometry><material name="finger_grey"><color rgba="0.3 0.3 0.3 1"/></material></visual>
    <visual><origin xyz="0 0 0.0916"/><geometry><sphere radius="0.005"/></geometry><material name="tip_red"><color rgba="0.8 0.1 0.1 1"/></material></visual>
    <collision name="tool_tip"><origin xyz="0 0 0.0916"/><geometry><sphere radius="0.005"/></geometry></collision>
  </link>
  <joint name="ft_sensor_weld" type="fixed">
    <parent link="ft_sensor_r"/><child link="gripper_r"/>
    <origin xyz="0 0 0.006" rpy="0 0 3.141592653589793"/>
  </joint>
  <frame name="tcp" link="gripper_r" xyz="0 0 0.0966" rpy="0 0 0"/>
  <drake:collision_filter_group name="yumi_right_arm">
    <drake:member link="yumi_body"/>
    <drake:member link="yumi_link_1_r"/>
    <drake:member link="yumi_link_2_r"/>
    <drake:member link="yumi_link_3_r"/>
    <drake:member link="yumi_link_4_r"/>
    <drake:member link="yumi_link_5_r"/>
    <drake:member link="yumi_link_6_r"/>
    <drake:member link="yumi_link_7_r"/>
    <drake:member link="ft_sensor_r"/>
    <drake:member link="gripper_r"/>
    <drake:ignored_collision_filter_group name="yumi_right_arm"/>
  </drake:collision_filter_group>
</robot>
