<?xml version="1.0"?>
<!--
  3-link planar arm (paper "Geometric Fabrics", Sec. VIII) in the world x-y plane.
  Joints joint1..joint3 are revolute about z, limits +-pi (scenes override them).
  Link lengths: link1 = 0.5 m, link2 = 0.4 m, link3 = 0.3 m; each link lies along its local +x axis.
  Collision geometry: a cylinder of radius 0.02 m along each link.
  Inertia: uniform rods of mass 1.0, 0.8, 0.6 kg (I = m L^2 / 12 about the centre, m r^2 / 2 about the axis).
  Frame "ee" sits at the tip of link3 (tcp = tip).
-->
<robot name="planar_arm">
  <link name="base"/>

  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.020833333333333332" iyz="0" izz="0.020833333333333332"/>
    </inertial>
    <collision>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.02" length="0.5"/>
      </geometry>
    </collision>
  </link>

  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.010666666666666666" iyz="0" izz="0.010666666666666666"/>
    </inertial>
    <collision>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.02" length="0.4"/>
      </geometry>
    </collision>
  </link>

  <link name="link3">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00012" ixy="0" ixz="0" iyy="0.0045" iyz="0" izz="0.0045"/>
    </inertial>
    <collision>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.02" length="0.3"/>
      </geometry>
    </collision>
  </link>

  <link name="ee"/>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="10"/>
  </joint>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="10"/>
  </joint>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="10"/>
  </joint>

  <joint name="ee_joint" type="fixed">
    <parent link="link3"/>
    <child link="ee"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
</robot>
