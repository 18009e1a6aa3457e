<?xml version="1.0"?>
<robot name="cricket">
  <link name="body">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="6"/><inertia ixx="0.025" ixy="0" ixz="0" iyy="0.1108" iyz="0" izz="0.1258"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.46 0.2 0.1"/></geometry><material name="body"><color rgba="0.25 0.30 0.35 1"/></material></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.46 0.2 0.1"/></geometry></collision>
  </link>
  <link name="fl_l1">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.4"/><inertia ixx="0.02021" ixy="0" ixz="0" iyy="0.02021" iyz="0" izz="0.04018"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.06"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
  </link>
  <link name="fl_l2">
    <inertial><origin xyz="0.0665 0 0.102" rpy="0 0 0"/><mass value="0.5"/><inertia ixx="0.0201333333" ixy="0" ixz="0" iyy="0.0208037083" iyz="0" izz="0.0408037083"/></inertial>
    <visual><origin xyz="0.0665 0 0.102" rpy="0 0 0"/><geometry><box size="0.133 0.04 0.04"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <visual><origin xyz="0 0 0.051" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.103"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <collision><origin xyz="0.0665 0 0.102" rpy="0 0 0"/><geometry><box size="0.133 0.04 0.04"/></geometry></collision>
  </link>
  <link name="fl_l3">
    <inertial><origin xyz="0.0925 0 0.0185" rpy="0 0 0"/><mass value="0.6"/><inertia ixx="0.02016" ixy="0" ixz="0" iyy="0.02179125" iyz="0" izz="0.04179125"/></inertial>
    <visual><origin xyz="0.0925 0 0.0185" rpy="0 0 0"/><geometry><box size="0.185 0.04 0.04"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <visual><origin xyz="0 0 0.00925" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.0195"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <collision><origin xyz="0.0925 0 0.0185" rpy="0 0 0"/><geometry><box size="0.185 0.04 0.04"/></geometry></collision>
  </link>
  <link name="fl_l4">
    <inertial><origin xyz="0.1098 0 0.0285" rpy="0 0 0"/><mass value="1.2"/><inertia ixx="0.02061" ixy="0" ixz="0" iyy="0.028067616" iyz="0" izz="0.048177616"/></inertial>
    <visual><origin xyz="0.1098 0 0.0285" rpy="0 0 0"/><geometry><box size="0.2196 0.06 0.05"/></geometry><material name="track"><color rgba="0.08 0.08 0.08 1"/></material></visual>
    <visual><origin xyz="-0 0 0.0285" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="track"><color rgba="0.08 0.08 0.08 1"/></material></visual>
    <visual><origin xyz="0.2196 0 0.0285" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="track"><color rgba="0.08 0.08 0.08 1"/></material></visual>
  </link>
  <joint name="fl_j1" type="revolute"><parent link="body"/><child link="fl_l1"/><origin xyz="0.2 0.1 0" rpy="3.14159265 -0 0"/><axis xyz="0 0 1"/><limit lower="-1.04719755" upper="1.04719755" effort="40" velocity="4"/><!-- home 0.000000 rad --></joint>
  <joint name="fl_j2" type="revolute"><parent link="fl_l1"/><child link="fl_l2"/><origin xyz="0 0 0" rpy="1.57079633 0 0"/><axis xyz="0 0 1"/><limit lower="-1.15741477" upper="3.03137544" effort="40" velocity="4"/><!-- home 0.936980 rad --></joint>
  <joint name="fl_j3" type="revolute"><parent link="fl_l2"/><child link="fl_l3"/><origin xyz="0.133 0 0.102" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-0.690723984" upper="3.49806622" effort="40" velocity="4"/><!-- home 1.403671 rad --></joint>
  <joint name="fl_j4" type="revolute"><parent link="fl_l3"/><child link="fl_l4"/><origin xyz="0.185 0 0.0185" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-5.13317826" upper="-0.944388053" effort="40" velocity="4"/><!-- home -3.038783 rad --></joint>
  <link name="fl_track_tip"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/><inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial></link>
  <joint name="fl_track_tip_joint" type="fixed"><parent link="fl_l4"/><child link="fl_track_tip"/><origin xyz="0.2196 0 0.0285" rpy="0 0 0"/></joint>
  <link name="fl_roller0"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fl_roller0_joint" type="continuous"><parent link="fl_l4"/><child link="fl_roller0"/><origin xyz="0 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fl_roller1"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fl_roller1_joint" type="continuous"><parent link="fl_l4"/><child link="fl_roller1"/><origin xyz="0.0313714286 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fl_roller2"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fl_roller2_joint" type="continuous"><parent link="fl_l4"/><child link="fl_roller2"/><origin xyz="0.0627428571 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fl_roller3"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fl_roller3_joint" type="continuous"><parent link="fl_l4"/><child link="fl_roller3"/><origin xyz="0.0941142857 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fl_roller4"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fl_roller4_joint" type="continuous"><parent link="fl_l4"/><child link="fl_roller4"/><origin xyz="0.125485714 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fl_roller5"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fl_roller5_joint" type="continuous"><parent link="fl_l4"/><child link="fl_roller5"/><origin xyz="0.156857143 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fl_roller6"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fl_roller6_joint" type="continuous"><parent link="fl_l4"/><child link="fl_roller6"/><origin xyz="0.188228571 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fl_roller7"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fl_roller7_joint" type="continuous"><parent link="fl_l4"/><child link="fl_roller7"/><origin xyz="0.2196 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fr_l1">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.4"/><inertia ixx="0.02021" ixy="0" ixz="0" iyy="0.02021" iyz="0" izz="0.04018"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.06"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
  </link>
  <link name="fr_l2">
    <inertial><origin xyz="0.0665 0 0.102" rpy="0 0 0"/><mass value="0.5"/><inertia ixx="0.0201333333" ixy="0" ixz="0" iyy="0.0208037083" iyz="0" izz="0.0408037083"/></inertial>
    <visual><origin xyz="0.0665 0 0.102" rpy="0 0 0"/><geometry><box size="0.133 0.04 0.04"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <visual><origin xyz="0 0 0.051" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.103"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <collision><origin xyz="0.0665 0 0.102" rpy="0 0 0"/><geometry><box size="0.133 0.04 0.04"/></geometry></collision>
  </link>
  <link name="fr_l3">
    <inertial><origin xyz="0.0925 0 0.0185" rpy="0 0 0"/><mass value="0.6"/><inertia ixx="0.02016" ixy="0" ixz="0" iyy="0.02179125" iyz="0" izz="0.04179125"/></inertial>
    <visual><origin xyz="0.0925 0 0.0185" rpy="0 0 0"/><geometry><box size="0.185 0.04 0.04"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <visual><origin xyz="0 0 0.00925" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.0195"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <collision><origin xyz="0.0925 0 0.0185" rpy="0 0 0"/><geometry><box size="0.185 0.04 0.04"/></geometry></collision>
  </link>
  <link name="fr_l4">
    <inertial><origin xyz="0.1098 0 0.0285" rpy="0 0 0"/><mass value="1.2"/><inertia ixx="0.02061" ixy="0" ixz="0" iyy="0.028067616" iyz="0" izz="0.048177616"/></inertial>
    <visual><origin xyz="0.1098 0 0.0285" rpy="0 0 0"/><geometry><box size="0.2196 0.06 0.05"/></geometry><material name="track"><color rgba="0.08 0.08 0.08 1"/></material></visual>
    <visual><origin xyz="-0 0 0.0285" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="track"><color rgba="0.08 0.08 0.08 1"/></material></visual>
    <visual><origin xyz="0.2196 0 0.0285" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="track"><color rgba="0.08 0.08 0.08 1"/></material></visual>
  </link>
  <joint name="fr_j1" type="revolute"><parent link="body"/><child link="fr_l1"/><origin xyz="0.2 -0.1 0" rpy="0 -0 0"/><axis xyz="0 0 1"/><limit lower="-1.04719755" upper="1.04719755" effort="40" velocity="4"/><!-- home 0.000000 rad --></joint>
  <joint name="fr_j2" type="revolute"><parent link="fr_l1"/><child link="fr_l2"/><origin xyz="0 0 0" rpy="1.57079633 0 0"/><axis xyz="0 0 1"/><limit lower="-3.03137544" upper="1.15741477" effort="40" velocity="4"/><!-- home -0.936980 rad --></joint>
  <joint name="fr_j3" type="revolute"><parent link="fr_l2"/><child link="fr_l3"/><origin xyz="0.133 0 0.102" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.49806622" upper="0.690723984" effort="40" velocity="4"/><!-- home -1.403671 rad --></joint>
  <joint name="fr_j4" type="revolute"><parent link="fr_l3"/><child link="fr_l4"/><origin xyz="0.185 0 0.0185" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="0.944388053" upper="5.13317826" effort="40" velocity="4"/><!-- home 3.038783 rad --></joint>
  <link name="fr_track_tip"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/><inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial></link>
  <joint name="fr_track_tip_joint" type="fixed"><parent link="fr_l4"/><child link="fr_track_tip"/><origin xyz="0.2196 0 0.0285" rpy="0 0 0"/></joint>
  <link name="fr_roller0"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fr_roller0_joint" type="continuous"><parent link="fr_l4"/><child link="fr_roller0"/><origin xyz="0 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fr_roller1"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fr_roller1_joint" type="continuous"><parent link="fr_l4"/><child link="fr_roller1"/><origin xyz="0.0313714286 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fr_roller2"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fr_roller2_joint" type="continuous"><parent link="fr_l4"/><child link="fr_roller2"/><origin xyz="0.0627428571 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fr_roller3"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fr_roller3_joint" type="continuous"><parent link="fr_l4"/><child link="fr_roller3"/><origin xyz="0.0941142857 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fr_roller4"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fr_roller4_joint" type="continuous"><parent link="fr_l4"/><child link="fr_roller4"/><origin xyz="0.125485714 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fr_roller5"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fr_roller5_joint" type="continuous"><parent link="fr_l4"/><child link="fr_roller5"/><origin xyz="0.156857143 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fr_roller6"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fr_roller6_joint" type="continuous"><parent link="fr_l4"/><child link="fr_roller6"/><origin xyz="0.188228571 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="fr_roller7"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="fr_roller7_joint" type="continuous"><parent link="fr_l4"/><child link="fr_roller7"/><origin xyz="0.2196 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rl_l1">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.4"/><inertia ixx="0.02021" ixy="0" ixz="0" iyy="0.02021" iyz="0" izz="0.04018"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.06"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
  </link>
  <link name="rl_l2">
    <inertial><origin xyz="0.0665 0 0.102" rpy="0 0 0"/><mass value="0.5"/><inertia ixx="0.0201333333" ixy="0" ixz="0" iyy="0.0208037083" iyz="0" izz="0.0408037083"/></inertial>
    <visual><origin xyz="0.0665 0 0.102" rpy="0 0 0"/><geometry><box size="0.133 0.04 0.04"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <visual><origin xyz="0 0 0.051" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.103"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <collision><origin xyz="0.0665 0 0.102" rpy="0 0 0"/><geometry><box size="0.133 0.04 0.04"/></geometry></collision>
  </link>
  <link name="rl_l3">
    <inertial><origin xyz="0.0925 0 0.0185" rpy="0 0 0"/><mass value="0.6"/><inertia ixx="0.02016" ixy="0" ixz="0" iyy="0.02179125" iyz="0" izz="0.04179125"/></inertial>
    <visual><origin xyz="0.0925 0 0.0185" rpy="0 0 0"/><geometry><box size="0.185 0.04 0.04"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <visual><origin xyz="0 0 0.00925" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.0195"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <collision><origin xyz="0.0925 0 0.0185" rpy="0 0 0"/><geometry><box size="0.185 0.04 0.04"/></geometry></collision>
  </link>
  <link name="rl_l4">
    <inertial><origin xyz="0.1098 0 0.0285" rpy="0 0 0"/><mass value="1.2"/><inertia ixx="0.02061" ixy="0" ixz="0" iyy="0.028067616" iyz="0" izz="0.048177616"/></inertial>
    <visual><origin xyz="0.1098 0 0.0285" rpy="0 0 0"/><geometry><box size="0.2196 0.06 0.05"/></geometry><material name="track"><color rgba="0.08 0.08 0.08 1"/></material></visual>
    <visual><origin xyz="-0 0 0.0285" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="track"><color rgba="0.08 0.08 0.08 1"/></material></visual>
    <visual><origin xyz="0.2196 0 0.0285" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="track"><color rgba="0.08 0.08 0.08 1"/></material></visual>
  </link>
  <joint name="rl_j1" type="revolute"><parent link="body"/><child link="rl_l1"/><origin xyz="-0.2 0.1 0" rpy="0 -0 3.14159265"/><axis xyz="0 0 1"/><limit lower="-1.04719755" upper="1.04719755" effort="40" velocity="4"/><!-- home 0.000000 rad --></joint>
  <joint name="rl_j2" type="revolute"><parent link="rl_l1"/><child link="rl_l2"/><origin xyz="0 0 0" rpy="1.57079633 0 0"/><axis xyz="0 0 1"/><limit lower="-2.53973654" upper="1.64905367" effort="40" velocity="4"/><!-- home -0.445341 rad --></joint>
  <joint name="rl_j3" type="revolute"><parent link="rl_l2"/><child link="rl_l3"/><origin xyz="0.133 0 0.102" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-4.38556018" upper="-0.196769977" effort="40" velocity="4"/><!-- home -2.291165 rad --></joint>
  <joint name="rl_j4" type="revolute"><parent link="rl_l3"/><child link="rl_l4"/><origin xyz="0.185 0 0.0185" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="0.118512638" upper="4.30730284" effort="40" velocity="4"/><!-- home 2.212908 rad --></joint>
  <link name="rl_track_tip"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/><inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial></link>
  <joint name="rl_track_tip_joint" type="fixed"><parent link="rl_l4"/><child link="rl_track_tip"/><origin xyz="0.2196 0 0.0285" rpy="0 0 0"/></joint>
  <link name="rl_roller0"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rl_roller0_joint" type="continuous"><parent link="rl_l4"/><child link="rl_roller0"/><origin xyz="0 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rl_roller1"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rl_roller1_joint" type="continuous"><parent link="rl_l4"/><child link="rl_roller1"/><origin xyz="0.0313714286 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rl_roller2"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rl_roller2_joint" type="continuous"><parent link="rl_l4"/><child link="rl_roller2"/><origin xyz="0.0627428571 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rl_roller3"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rl_roller3_joint" type="continuous"><parent link="rl_l4"/><child link="rl_roller3"/><origin xyz="0.0941142857 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rl_roller4"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rl_roller4_joint" type="continuous"><parent link="rl_l4"/><child link="rl_roller4"/><origin xyz="0.125485714 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rl_roller5"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rl_roller5_joint" type="continuous"><parent link="rl_l4"/><child link="rl_roller5"/><origin xyz="0.156857143 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rl_roller6"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rl_roller6_joint" type="continuous"><parent link="rl_l4"/><child link="rl_roller6"/><origin xyz="0.188228571 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rl_roller7"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rl_roller7_joint" type="continuous"><parent link="rl_l4"/><child link="rl_roller7"/><origin xyz="0.2196 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rr_l1">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.4"/><inertia ixx="0.02021" ixy="0" ixz="0" iyy="0.02021" iyz="0" izz="0.04018"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.06"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
  </link>
  <link name="rr_l2">
    <inertial><origin xyz="0.0665 0 0.102" rpy="0 0 0"/><mass value="0.5"/><inertia ixx="0.0201333333" ixy="0" ixz="0" iyy="0.0208037083" iyz="0" izz="0.0408037083"/></inertial>
    <visual><origin xyz="0.0665 0 0.102" rpy="0 0 0"/><geometry><box size="0.133 0.04 0.04"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <visual><origin xyz="0 0 0.051" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.103"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <collision><origin xyz="0.0665 0 0.102" rpy="0 0 0"/><geometry><box size="0.133 0.04 0.04"/></geometry></collision>
  </link>
  <link name="rr_l3">
    <inertial><origin xyz="0.0925 0 0.0185" rpy="0 0 0"/><mass value="0.6"/><inertia ixx="0.02016" ixy="0" ixz="0" iyy="0.02179125" iyz="0" izz="0.04179125"/></inertial>
    <visual><origin xyz="0.0925 0 0.0185" rpy="0 0 0"/><geometry><box size="0.185 0.04 0.04"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <visual><origin xyz="0 0 0.00925" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.0195"/></geometry><material name="leg"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <collision><origin xyz="0.0925 0 0.0185" rpy="0 0 0"/><geometry><box size="0.185 0.04 0.04"/></geometry></collision>
  </link>
  <link name="rr_l4">
    <inertial><origin xyz="0.1098 0 0.0285" rpy="0 0 0"/><mass value="1.2"/><inertia ixx="0.02061" ixy="0" ixz="0" iyy="0.028067616" iyz="0" izz="0.048177616"/></inertial>
    <visual><origin xyz="0.1098 0 0.0285" rpy="0 0 0"/><geometry><box size="0.2196 0.06 0.05"/></geometry><material name="track"><color rgba="0.08 0.08 0.08 1"/></material></visual>
    <visual><origin xyz="-0 0 0.0285" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="track"><color rgba="0.08 0.08 0.08 1"/></material></visual>
    <visual><origin xyz="0.2196 0 0.0285" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry><material name="track"><color rgba="0.08 0.08 0.08 1"/></material></visual>
  </link>
  <joint name="rr_j1" type="revolute"><parent link="body"/><child link="rr_l1"/><origin xyz="-0.2 -0.1 0" rpy="3.14159265 -0 3.14159265"/><axis xyz="0 0 1"/><limit lower="-1.04719755" upper="1.04719755" effort="40" velocity="4"/><!-- home 0.000000 rad --></joint>
  <joint name="rr_j2" type="revolute"><parent link="rr_l1"/><child link="rr_l2"/><origin xyz="0 0 0" rpy="1.57079633 0 0"/><axis xyz="0 0 1"/><limit lower="-1.64905367" upper="2.53973654" effort="40" velocity="4"/><!-- home 0.445341 rad --></joint>
  <joint name="rr_j3" type="revolute"><parent link="rr_l2"/><child link="rr_l3"/><origin xyz="0.133 0 0.102" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="0.196769977" upper="4.38556018" effort="40" velocity="4"/><!-- home 2.291165 rad --></joint>
  <joint name="rr_j4" type="revolute"><parent link="rr_l3"/><child link="rr_l4"/><origin xyz="0.185 0 0.0185" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-4.30730284" upper="-0.118512638" effort="40" velocity="4"/><!-- home -2.212908 rad --></joint>
  <link name="rr_track_tip"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/><inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial></link>
  <joint name="rr_track_tip_joint" type="fixed"><parent link="rr_l4"/><child link="rr_track_tip"/><origin xyz="0.2196 0 0.0285" rpy="0 0 0"/></joint>
  <link name="rr_roller0"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rr_roller0_joint" type="continuous"><parent link="rr_l4"/><child link="rr_roller0"/><origin xyz="0 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rr_roller1"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rr_roller1_joint" type="continuous"><parent link="rr_l4"/><child link="rr_roller1"/><origin xyz="0.0313714286 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rr_roller2"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rr_roller2_joint" type="continuous"><parent link="rr_l4"/><child link="rr_roller2"/><origin xyz="0.0627428571 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rr_roller3"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rr_roller3_joint" type="continuous"><parent link="rr_l4"/><child link="rr_roller3"/><origin xyz="0.0941142857 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rr_roller4"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rr_roller4_joint" type="continuous"><parent link="rr_l4"/><child link="rr_roller4"/><origin xyz="0.125485714 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rr_roller5"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rr_roller5_joint" type="continuous"><parent link="rr_l4"/><child link="rr_roller5"/><origin xyz="0.156857143 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rr_roller6"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rr_roller6_joint" type="continuous"><parent link="rr_l4"/><child link="rr_roller6"/><origin xyz="0.188228571 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="rr_roller7"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0075"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="3.25e-06" iyz="0" izz="3.375e-06"/></inertial><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.05"/></geometry></collision></link>
  <joint name="rr_roller7_joint" type="continuous"><parent link="rr_l4"/><child link="rr_roller7"/><origin xyz="0.2196 0 0.0285" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
</robot>
