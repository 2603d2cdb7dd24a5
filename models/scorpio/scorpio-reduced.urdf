<?xml version="1.0"?>
<!-- Scorpio, reduced: the 8-DOF model of the paper's section IV (wrist joints fixed at 0). Our own model of the HCRL/Apptronik arm (the real geometry is not
     published). Every number is explained in README.md. The two parallelogram loops are cut
     at their fourth pivot; the closures live in scorpio.toml. Gravity is along -z of base_link. -->
<robot name="scorpio-reduced">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
  </link>

  <!-- Base yaw. -->
  <joint name="yaw1" type="revolute">
    <parent link="base_link"/>
    <child link="yaw1_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="80" velocity="3"/>
  </joint>
  <link name="yaw1_link">
    <inertial>
      <origin xyz="0.03 0 -0.09" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.003"/>
    </inertial>
  </link>

  <!-- Parallelogram 1: driving rocker (upper_arm_a), coupler (elbow_link), passive rocker
       (upper_arm_b, cut at its far pivot). -->
  <joint name="pitch1" type="revolute">
    <parent link="yaw1_link"/>
    <child link="upper_arm_a"/>
    <origin xyz="0.05 0 -0.10" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.4" upper="1.4" effort="150" velocity="2"/>
  </joint>
  <link name="upper_arm_a">
    <inertial>
      <origin xyz="0.20 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0006" ixy="0" ixz="0" iyy="0.016" iyz="0" izz="0.016"/>
    </inertial>
  </link>
  <joint name="pitch1_passive_a" type="revolute">
    <parent link="upper_arm_a"/>
    <child link="elbow_link"/>
    <origin xyz="0.40 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.4" upper="1.4" effort="0" velocity="2"/>
  </joint>
  <link name="elbow_link">
    <inertial>
      <origin xyz="0.03 0 -0.04" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0015"/>
    </inertial>
  </link>
  <joint name="pitch1_passive_b" type="revolute">
    <parent link="elbow_link"/>
    <child link="upper_arm_b"/>
    <origin xyz="0 0 -0.08" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.4" upper="1.4" effort="0" velocity="2"/>
  </joint>
  <link name="upper_arm_b">
    <inertial>
      <origin xyz="-0.20 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.01067" iyz="0" izz="0.01067"/>
    </inertial>
  </link>

  <!-- Yaw 2, on the coupler (which stays parallel to yaw1_link, so this axis stays vertical). -->
  <joint name="yaw2" type="revolute">
    <parent link="elbow_link"/>
    <child link="yaw2_link"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="40" velocity="3"/>
  </joint>
  <link name="yaw2_link">
    <inertial>
      <origin xyz="0.02 0 -0.05" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.0008"/>
    </inertial>
  </link>

  <!-- Parallelogram 2: driving rocker (forearm_a), coupler (wrist_link), passive rocker
       (forearm_b, cut at its far pivot). -->
  <joint name="pitch2" type="revolute">
    <parent link="yaw2_link"/>
    <child link="forearm_a"/>
    <origin xyz="0.03 0 -0.04" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.57" upper="1.57" effort="60" velocity="2"/>
  </joint>
  <link name="forearm_a">
    <inertial>
      <origin xyz="0.08 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.00107" iyz="0" izz="0.00107"/>
    </inertial>
  </link>
  <joint name="pitch2_passive_a" type="revolute">
    <parent link="forearm_a"/>
    <child link="wrist_link"/>
    <origin xyz="0.16 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.57" upper="1.57" effort="0" velocity="2"/>
  </joint>
  <link name="wrist_link">
    <inertial>
      <origin xyz="0.015 0 -0.03" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="pitch2_passive_b" type="revolute">
    <parent link="wrist_link"/>
    <child link="forearm_b"/>
    <origin xyz="0 0 -0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.57" upper="1.57" effort="0" velocity="2"/>
  </joint>
  <link name="forearm_b">
    <inertial>
      <origin xyz="-0.08 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.00064" iyz="0" izz="0.00064"/>
    </inertial>
  </link>

  <!-- The 3-DOF wrist, rigid (fixed at 0): merged into wrist_link by the generator. -->
  <joint name="wrist_yaw" type="fixed">
    <parent link="wrist_link"/>
    <child link="wrist_yaw_link"/>
    <origin xyz="0.02 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="15" velocity="4"/>
  </joint>
  <link name="wrist_yaw_link">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="wrist_pitch" type="fixed">
    <parent link="wrist_yaw_link"/>
    <child link="wrist_pitch_link"/>
    <origin xyz="0 0 -0.04" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.57" upper="1.57" effort="15" velocity="4"/>
  </joint>
  <link name="wrist_pitch_link">
    <inertial>
      <origin xyz="0.015 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <joint name="wrist_roll" type="fixed">
    <parent link="wrist_pitch_link"/>
    <child link="hand_link"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="4"/>
  </joint>
  <link name="hand_link">
    <inertial>
      <origin xyz="0.06 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>
    </inertial>
  </link>
</robot>
