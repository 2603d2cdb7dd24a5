<?xml version="1.0"?>
<!-- A wrist (revolute about z) and two prismatic fingers along ±y. The right finger is coupled
     to the left by a linkage: q_right = 0.5 q_left + 0.01 (a URDF mimic). -->
<robot name="gripper">
  <link name="palm"/>
  <joint name="wrist" type="revolute">
    <parent link="palm"/>
    <child link="hand"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="5" velocity="3"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0008"/>
    </inertial>
  </link>
  <joint name="finger_left" type="prismatic">
    <parent link="hand"/>
    <child link="left"/>
    <origin xyz="0.01 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.05" effort="20" velocity="0.1"/>
  </joint>
  <link name="left">
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="5e-6"/>
    </inertial>
  </link>
  <joint name="finger_right" type="prismatic">
    <parent link="hand"/>
    <child link="right"/>
    <origin xyz="-0.01 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.05" effort="20" velocity="0.1"/>
    <mimic joint="finger_left" multiplier="0.5" offset="0.01"/>
  </joint>
  <link name="right">
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="5e-6"/>
    </inertial>
  </link>
</robot>
