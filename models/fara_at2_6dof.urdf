<?xml version="1.0"?>
<!--
  Samsung FARA AT2, all six joints: waist, shoulder, elbow (identical to fara_at2.urdf
  except that link3 is the forearm alone) and a wrist of forearm roll (x), wrist pitch (y)
  and flange roll (x), whose pitch and flange-roll axes meet at the wrist centre.
  Representative inertial data: see models/README.md for the values and their reasoning.
  Zero pose: upper arm vertical, forearm and wrist horizontal along +x; the flange face
  is 0.38 m from the elbow (link6 frame x = 0.02 m), as in fara_at2.urdf.
-->
<robot name="fara_at2_6dof">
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

  <!-- Forearm alone (0.22 m to the forearm-roll bearing). The three wrist motors sit at its
       elbow end, which puts its COM near the elbow and keeps the total of link3..link6
       (2.8 kg, COM 0.170 m from the elbow) that of fara_at2.urdf's lumped link3. -->
  <link name="link3">
    <inertial>
      <origin xyz="0.062 0 0"/>
      <mass value="1.65"/>
      <inertia ixx="0.0018" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0075"/>
    </inertial>
    <visual>
      <origin xyz="0.10 0 0"/>
      <geometry><box size="0.20 0.08 0.08"/></geometry>
      <material name="fara_ivory"/>
    </visual>
    <visual>
      <origin xyz="0.04 0 0.055"/>
      <geometry><box size="0.08 0.07 0.03"/></geometry>
      <material name="fara_dark"/>
    </visual>
    <visual>
      <origin xyz="0.21 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.045" length="0.02"/></geometry>
      <material name="fara_blue"/>
    </visual>
  </link>

  <!-- Forearm roll (J4): about the forearm axis. -->
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.22 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.14" upper="3.14" effort="500" velocity="6.0"/>
  </joint>

  <!-- Wrist housing: a roll drum and the fork that carries the pitch axis. -->
  <link name="link4">
    <inertial>
      <origin xyz="0.06 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0009" iyz="0" izz="0.0009"/>
    </inertial>
    <visual>
      <origin xyz="0.03 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
      <material name="fara_ivory"/>
    </visual>
    <visual>
      <origin xyz="0.095 0.042 0"/>
      <geometry><box size="0.07 0.012 0.07"/></geometry>
      <material name="fara_ivory"/>
    </visual>
    <visual>
      <origin xyz="0.095 -0.042 0"/>
      <geometry><box size="0.07 0.012 0.07"/></geometry>
      <material name="fara_ivory"/>
    </visual>
  </link>

  <!-- Wrist pitch (J5): about y, at the wrist centre (0.34 m from the elbow). -->
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.12 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.09" upper="2.09" effort="500" velocity="6.0"/>
  </joint>

  <!-- Wrist pitch body: the hub between the fork plates and the flange-roll bearing. -->
  <link name="link5">
    <inertial>
      <origin xyz="0.01 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="0.00026" ixy="0" ixz="0" iyy="0.00021" iyz="0" izz="0.00026"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.035" length="0.072"/></geometry>
      <material name="fara_blue"/>
    </visual>
    <visual>
      <origin xyz="0.01 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.028" length="0.02"/></geometry>
      <material name="fara_ivory"/>
    </visual>
  </link>

  <!-- Flange roll (J6): about x, through the wrist centre. -->
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.02 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.28" upper="6.28" effort="500" velocity="8.0"/>
  </joint>

  <!-- Tool flange (face at x = 0.02 m): axisymmetric about x. -->
  <link name="link6">
    <inertial>
      <origin xyz="0.01 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.000135" ixy="0" ixz="0" iyy="0.000078" iyz="0" izz="0.000078"/>
    </inertial>
    <visual>
      <origin xyz="0.01 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
      <material name="fara_dark"/>
    </visual>
    <visual>
      <origin xyz="0.019 0.02 0"/>
      <geometry><box size="0.004 0.006 0.006"/></geometry>
      <material name="fara_blue"/>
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
  <!-- Wrist: small servos (50-100 W class) behind 1:100 harmonic drives. -->
  <transmission name="joint4_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint4_motor">
      <drake:rotor_inertia value="5.0e-6"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <transmission name="joint5_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint5_motor">
      <drake:rotor_inertia value="4.0e-6"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <transmission name="joint6_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint6_motor">
      <drake:rotor_inertia value="2.5e-6"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
</robot>
