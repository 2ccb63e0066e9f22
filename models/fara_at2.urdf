<?xml version="1.0"?>
<!--
  Samsung FARA AT2, first three joints (waist, shoulder, elbow).
  Representative inertial data: see models/README.md for the values and their reasoning.
  Zero pose: upper arm vertical, forearm horizontal along +x.
-->
<robot name="fara_at2">
  <material name="fara_ivory"><color rgba="0.92 0.91 0.86 1"/></material>
  <material name="fara_blue"><color rgba="0.12 0.30 0.62 1"/></material>
  <material name="fara_dark"><color rgba="0.18 0.18 0.20 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.10"/>
      <mass value="12.0"/>
      <inertia ixx="0.08" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.015"/>
      <geometry><box size="0.30 0.30 0.03"/></geometry>
      <material name="fara_dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.11"/>
      <geometry><cylinder radius="0.10" length="0.16"/></geometry>
      <material name="fara_ivory"/>
    </visual>
  </link>

  <!-- Waist: vertical axis. -->
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.19"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.97" upper="2.97" effort="1500" velocity="5.0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.10"/>
      <mass value="7.0"/>
      <inertia ixx="0.0375" ixy="0" ixz="0" iyy="0.0375" iyz="0" izz="0.0284"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06"/>
      <geometry><cylinder radius="0.09" length="0.12"/></geometry>
      <material name="fara_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.20" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.075" length="0.18"/></geometry>
      <material name="fara_blue"/>
    </visual>
  </link>

  <!-- Shoulder: horizontal axis. -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.20"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="1500" velocity="5.0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.15"/>
      <mass value="4.5"/>
      <inertia ixx="0.0375" ixy="0" ixz="0" iyy="0.0368" iyz="0" izz="0.0068"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15"/>
      <geometry><box size="0.09 0.10 0.30"/></geometry>
      <material name="fara_ivory"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.30" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.06" length="0.14"/></geometry>
      <material name="fara_blue"/>
    </visual>
  </link>

  <!-- Elbow: horizontal axis, parallel to the shoulder. -->
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.30"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="1500" velocity="5.0"/>
  </joint>

  <!-- Forearm with the wrist and flange lumped in. -->
  <link name="link3">
    <inertial>
      <origin xyz="0.17 0 0"/>
      <mass value="2.8"/>
      <inertia ixx="0.0030" ixy="0" ixz="0" iyy="0.0254" iyz="0" izz="0.0254"/>
    </inertial>
    <visual>
      <origin xyz="0.16 0 0"/>
      <geometry><box size="0.32 0.08 0.08"/></geometry>
      <material name="fara_ivory"/>
    </visual>
    <visual>
      <origin xyz="0.34 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.035" length="0.04"/></geometry>
      <material name="fara_blue"/>
    </visual>
    <visual>
      <origin xyz="0.37 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.025" length="0.02"/></geometry>
      <material name="fara_dark"/>
    </visual>
  </link>

  <!-- Motors and gears: reflected rotor inertia = rotor_inertia * gear_ratio^2. -->
  <transmission name="joint1_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint1_motor">
      <drake:rotor_inertia value="4.5e-5"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <transmission name="joint2_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint2_motor">
      <drake:rotor_inertia value="5.0e-5"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <transmission name="joint3_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint3_motor">
      <drake:rotor_inertia value="3.0e-5"/>
      <drake:gear_ratio value="80"/>
    </actuator>
  </transmission>
</robot>
