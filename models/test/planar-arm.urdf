<?xml version="1.0"?>
<!-- A 2-link planar arm for the closed-form check of the generated M and b (tests only).
     Both joints turn about the base y axis; the links lie in the base x-z plane.
     It is written awkwardly on purpose, to exercise the generator's general paths:
     joint 1's frame is yawed by 45 deg, so its axis is the non-principal (0.7071, 0.7071, 0)
     and the link offsets and inertia frame are yawed back; joint 2's frame is rolled by
     90 deg, so its axis is written as (0, 0, -1); the tip mass hangs on a fixed joint. -->
<robot name="planar-arm">
  <link name="base"/>
  <joint name="shoulder" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0.7853981633974483"/>
    <axis xyz="0.7071067811865476 0.7071067811865476 0"/>
  </joint>
  <link name="link1">
    <!-- l1 = 0.5 along base x; centre of mass at lc1 = 0.2; inertia about the axis 0.03. -->
    <inertial>
      <origin xyz="0.1414213562373095 -0.1414213562373095 0" rpy="0 0 -0.7853981633974483"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.025"/>
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.35355339059327373 -0.35355339059327373 0" rpy="1.5707963267948966 0 -0.7853981633974483"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <link name="link2">
    <!-- l2 = 0.4; the link alone: 1.0 kg at 0.15, inertia about the axis 0.01. -->
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="tip_mount" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip">
    <!-- A 0.5 kg point-like payload at the tip (tiny inertia). -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/>
    </inertial>
  </link>
</robot>
