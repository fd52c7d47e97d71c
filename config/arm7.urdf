<?xml version="1.0"?>
<!-- A 7-DOF non-planar arm (axes alternate z / y, offsets in y and x so that no two axes
     are parallel throughout), with a fixed tool flange. Made up for tests and benchmarks. -->
<robot name="arm7">
  <link name="base_link"><inertial><origin xyz="0 0 0.05"/><mass value="4.0"/><inertia ixx="0.04" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.02"/></inertial></link>
  <link name="link1"><inertial><origin xyz="0 0 0.15"/><mass value="4.0"/><inertia ixx="0.04" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.02"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0 0 0.2"/><mass value="3.5"/><inertia ixx="0.035" ixy="0" ixz="0" iyy="0.035" iyz="0" izz="0.0175"/></inertial></link>
  <link name="link3"><inertial><origin xyz="0 0 0.15"/><mass value="3.0"/><inertia ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.015"/></inertial></link>
  <link name="link4"><inertial><origin xyz="0 0 0.18"/><mass value="2.5"/><inertia ixx="0.025" ixy="0" ixz="0" iyy="0.025" iyz="0" izz="0.0125"/></inertial></link>
  <link name="link5"><inertial><origin xyz="0 0 0.1"/><mass value="1.5"/><inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.0075"/></inertial></link>
  <link name="link6"><inertial><origin xyz="0 0 0.05"/><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.005"/></inertial></link>
  <link name="link7"><inertial><origin xyz="0 0 0.03"/><mass value="0.5"/><inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0025"/></inertial></link>
  <link name="tool"><inertial><origin xyz="0 0 0.05"/><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.967060" upper="2.967060" effort="150" velocity="2"/></joint>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0.0 0.3" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.094395" upper="2.094395" effort="150" velocity="2"/></joint>
  <joint name="joint3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0 0 0.4" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.967060" upper="2.967060" effort="80" velocity="2"/></joint>
  <joint name="joint4" type="revolute"><parent link="link3"/><child link="link4"/><origin xyz="0.0 0 0.3" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="-2.094395" upper="2.094395" effort="80" velocity="2"/></joint>
  <joint name="joint5" type="revolute"><parent link="link4"/><child link="link5"/><origin xyz="0 0 0.35" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.967060" upper="2.967060" effort="30" velocity="2"/></joint>
  <joint name="joint6" type="revolute"><parent link="link5"/><child link="link6"/><origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.094395" upper="2.094395" effort="20" velocity="2"/></joint>
  <joint name="joint7" type="continuous"><parent link="link6"/><child link="link7"/><origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit effort="10" velocity="2"/></joint>
  <joint name="flange" type="fixed"><parent link="link7"/><child link="tool"/><origin xyz="0 0 0.06" rpy="0 0 0"/></joint>
</robot>
