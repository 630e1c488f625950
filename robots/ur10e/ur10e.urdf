<?xml version="1.0" encoding="utf-8"?>
<!-- Universal Robots UR10e, kinematics from its published standard D-H parameters:
       d1 = 0.1807, a2 = -0.6127, a3 = -0.57155, d4 = 0.17415, d5 = 0.11985, d6 = 0.11655 m,
       alpha = [pi/2, 0, 0, pi/2, -pi/2, 0].
     Same links, joints and frames as the classic ROS ur_description UR5 URDF of
     example-robot-data (base_link, base = base_link * Rz(pi), shoulder_pan_joint ...
     wrist_3_joint, ee_link, tool0), with UR10e numbers:
       shoulder_height = d1, upper_arm_length = -a2, forearm_length = -a3,
       wrist_2_length = d5, wrist_3_length = d6,
       shoulder_offset = 0.176, elbow_offset = 0.137,
       wrist_1_length = d4 - shoulder_offset + elbow_offset = 0.13515
     (ros-industrial ur_description, config/ur10e/physical_parameters.yaml, "measured
     from model": shoulder_offset 0.1762, elbow at 0.1762 - 0.0393 = 0.1369).
     Joints 2, 3 and 4 are parallel (axis y): only shoulder_offset - elbow_offset +
     wrist_1_length (= d4) matters to the kinematics; the split places the joint frames
     on the link bodies. robots/ur10e.toml holds the matching modified D-H table;
     study.robot.load_robot checks that the two agree.
     Geometry: plain cylinders (no meshes). Masses: UR's published UR10e link masses;
     inertias: of solid cylinders of those masses (plausible, not measured).
     Joint limits: +-2 pi, elbow +-pi. -->
<robot name="ur10e">
  <link name="base_link">
    <visual>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <geometry>
        <cylinder length="0.038" radius="0.075"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <geometry>
        <cylinder length="0.038" radius="0.075"/>
      </geometry>
    </collision>
    <inertial>
      <mass value="4.0"/>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <inertia ixx="0.00610633333" ixy="0.0" ixz="0.0" iyy="0.00610633333" iyz="0.0" izz="0.01125"/>
    </inertial>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.1807"/>
    <axis xyz="0 0 1"/>
    <limit effort="330.0" lower="-6.283185307179586" upper="6.283185307179586" velocity="2.094"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="shoulder_link">
    <visual>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <geometry>
        <cylinder length="0.178" radius="0.075"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <geometry>
        <cylinder length="0.178" radius="0.075"/>
      </geometry>
    </collision>
    <inertial>
      <mass value="7.369"/>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <inertia ixx="0.0298192726" ixy="0.0" ixz="0.0" iyy="0.0298192726" iyz="0.0" izz="0.0207253125"/>
    </inertial>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin rpy="0.0 1.5707963267948966 0.0" xyz="0.0 0.176 0.0"/>
    <axis xyz="0 1 0"/>
    <limit effort="330.0" lower="-6.283185307179586" upper="6.283185307179586" velocity="2.094"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="upper_arm_link">
    <visual>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.30635"/>
      <geometry>
        <cylinder length="0.6127" radius="0.075"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.30635"/>
      <geometry>
        <cylinder length="0.6127" radius="0.075"/>
      </geometry>
    </collision>
    <inertial>
      <mass value="13.051"/>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.30635"/>
      <inertia ixx="0.426633155" ixy="0.0" ixz="0.0" iyy="0.426633155" iyz="0.0" izz="0.0367059375"/>
    </inertial>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 -0.137 0.6127"/>
    <axis xyz="0 1 0"/>
    <limit effort="150.0" lower="-3.141592653589793" upper="3.141592653589793" velocity="3.142"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="forearm_link">
    <visual>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.285775"/>
      <geometry>
        <cylinder length="0.57155" radius="0.06"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.285775"/>
      <geometry>
        <cylinder length="0.57155" radius="0.06"/>
      </geometry>
    </collision>
    <inertial>
      <mass value="3.989"/>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.285775"/>
      <inertia ixx="0.112180454" ixy="0.0" ixz="0.0" iyy="0.112180454" iyz="0.0" izz="0.0071802"/>
    </inertial>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin rpy="0.0 1.5707963267948966 0.0" xyz="0.0 0.0 0.57155"/>
    <axis xyz="0 1 0"/>
    <limit effort="56.0" lower="-6.283185307179586" upper="6.283185307179586" velocity="3.142"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="wrist_1_link">
    <visual>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <geometry>
        <cylinder length="0.12" radius="0.045"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <geometry>
        <cylinder length="0.12" radius="0.045"/>
      </geometry>
    </collision>
    <inertial>
      <mass value="2.1"/>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <inertia ixx="0.003583125" ixy="0.0" ixz="0.0" iyy="0.003583125" iyz="0.0" izz="0.00212625"/>
    </inertial>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.13515000000000002 0.0"/>
    <axis xyz="0 0 1"/>
    <limit effort="56.0" lower="-6.283185307179586" upper="6.283185307179586" velocity="3.142"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="wrist_2_link">
    <visual>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <geometry>
        <cylinder length="0.12" radius="0.045"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <geometry>
        <cylinder length="0.12" radius="0.045"/>
      </geometry>
    </collision>
    <inertial>
      <mass value="1.98"/>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <inertia ixx="0.003378375" ixy="0.0" ixz="0.0" iyy="0.003378375" iyz="0.0" izz="0.00200475"/>
    </inertial>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.11985"/>
    <axis xyz="0 1 0"/>
    <limit effort="56.0" lower="-6.283185307179586" upper="6.283185307179586" velocity="3.142"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="wrist_3_link">
    <visual>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <geometry>
        <cylinder length="0.04" radius="0.045"/>
      </geometry>
    </visual>
    <collision>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <geometry>
        <cylinder length="0.04" radius="0.045"/>
      </geometry>
    </collision>
    <inertial>
      <mass value="0.615"/>
      <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
      <inertia ixx="0.00039334375" ixy="0.0" ixz="0.0" iyy="0.00039334375" iyz="0.0" izz="0.0006226875"/>
    </inertial>
  </link>
  <joint name="ee_fixed_joint" type="fixed">
    <origin rpy="0.0 0.0 1.5707963267948966" xyz="0.0 0.11655 0.0"/>
    <parent link="wrist_3_link"/>
    <child link="ee_link"/>
  </joint>
  <link name="ee_link">
    <inertial>
      <mass value="0"/>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <!-- ROS base_link to UR 'Base' coordinates transform -->
  <link name="base">
    <inertial>
      <mass value="0"/>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="base_link-base_fixed_joint" type="fixed">
    <origin rpy="0.0 0.0 -3.141592653589793" xyz="0.0 0.0 0.0"/>
    <parent link="base_link"/>
    <child link="base"/>
  </joint>
  <!-- Frame coincident with the all-zeros TCP on the UR controller -->
  <link name="tool0">
    <inertial>
      <mass value="0"/>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <origin rpy="-1.5707963267948966 0.0 0.0" xyz="0.0 0.11655 0.0"/>
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
  </joint>
  <link name="world"/>
  <joint name="world_joint" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>
  </joint>
</robot>
