<?xml version="1.0"?>
<!-- 4-link (3-DOF) planar arm of Jhuang, Juang, Shih and Chen, Machines 11, 200 (2023),
     Table 1: r = 0.36 / 0.45 / 0.30 m, m = 25 / 26 / 18 kg, CoM at mid-link. Joint axes -y
     (positive angles lift a link towards +z). Inertias: solid rods of radius 0.04 m. -->
<robot name="jhuang2023_4link">
  <link name="link1">
    <inertial><origin xyz="0 0 0"/><mass value="10.0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.18 0 0"/><mass value="25"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.28" iyz="0" izz="0.28"/></inertial>
    <visual><origin xyz="0.18 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.04" length="0.36"/></geometry></visual>
  </link>
  <link name="link3">
    <inertial><origin xyz="0.225 0 0"/><mass value="26"/><inertia ixx="0.0208" ixy="0" ixz="0" iyy="0.44915" iyz="0" izz="0.44915"/></inertial>
    <visual><origin xyz="0.225 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.04" length="0.45"/></geometry></visual>
  </link>
  <link name="link4">
    <inertial><origin xyz="0.15 0 0"/><mass value="18"/><inertia ixx="0.0144" ixy="0" ixz="0" iyy="0.1422" iyz="0" izz="0.1422"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592654" upper="3.141592654" effort="600" velocity="2.0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.36 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592654" upper="3.141592654" effort="320" velocity="2.0"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.45 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592654" upper="3.141592654" effort="100" velocity="2.0"/>
  </joint>
</robot>
