<?xml version="1.0"?>
<!-- cafe_bot: a dual-arm mobile manipulator in the spirit of the paper's SEED-noid robot.
     Primitives only. Z up, X forward (REP 103). A mobile base, a lifting torso, a pan-tilt head carrying
     the camera, and two arms of six revolute joints, each with a one-joint parallel gripper (the second
     finger mimics the first). The base moves in the plane; its pose is not a URDF joint. -->
<robot name="cafe_bot">
  <material name="body"><color rgba="0.85 0.86 0.88 1"/></material>
  <material name="dark"><color rgba="0.18 0.19 0.22 1"/></material>
  <material name="accent"><color rgba="0.16 0.47 0.78 1"/></material>
  <material name="glass"><color rgba="0.05 0.05 0.08 1"/></material>
  <link name="base_link">
    <visual><origin xyz="0 0 0.15" rpy="0 0 0"/><geometry><cylinder radius="0.28" length="0.26"/></geometry><material name="dark"/></visual>
    <!-- The fixed column the torso slides on, so a lifted torso shows no gap. -->
    <visual><origin xyz="0 0 0.55" rpy="0 0 0"/><geometry><box size="0.18 0.26 0.6"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.15" rpy="0 0 0"/><geometry><cylinder radius="0.28" length="0.26"/></geometry></collision>
    <inertial><mass value="30"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="torso_link">
    <visual><origin xyz="0 0 0.31" rpy="0 0 0"/><geometry><box size="0.24 0.34 0.62"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 0.31" rpy="0 0 0"/><geometry><box size="0.24 0.34 0.62"/></geometry></collision>
    <inertial><mass value="10"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="torso_lift_joint" type="prismatic">
    <parent link="base_link"/>
    <child link="torso_link"/>
    <origin xyz="0 0 0.28" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="0.35" effort="50" velocity="0.2"/>
  </joint>
  <link name="head_pan_link">
    <visual><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.08"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.08"/></geometry></collision>
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="head_pan_joint" type="revolute">
    <parent link="torso_link"/>
    <child link="head_pan_link"/>
    <origin xyz="0 0 0.62" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="50" velocity="1.5"/>
  </joint>
  <link name="head_tilt_link">
    <visual><origin xyz="0.01 0 0.0" rpy="0 0 0"/><geometry><box size="0.14 0.22 0.13"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0.01 0 0.0" rpy="0 0 0"/><geometry><box size="0.14 0.22 0.13"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="head_tilt_joint" type="revolute">
    <parent link="head_pan_link"/>
    <child link="head_tilt_link"/>
    <origin xyz="0 0 0.14" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="1.25" effort="50" velocity="1.5"/>
  </joint>
  <link name="head_camera_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.02 0.12 0.04"/></geometry><material name="glass"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.02 0.12 0.04"/></geometry></collision>
    <inertial><mass value="0.1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="head_camera_joint" type="fixed">
    <parent link="head_tilt_link"/>
    <child link="head_camera_link"/>
    <origin xyz="0.08 0 0.015" rpy="0 0 0"/>
  </joint>
  <link name="left_shoulder_pan_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.08"/></geometry><material name="accent"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.08"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="left_shoulder_pan_joint" type="revolute">
    <parent link="torso_link"/>
    <child link="left_shoulder_pan_link"/>
    <origin xyz="0 0.23 0.52" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7" upper="1.7" effort="50" velocity="1.5"/>
  </joint>
  <link name="left_shoulder_lift_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="left_shoulder_lift_joint" type="revolute">
    <parent link="left_shoulder_pan_link"/>
    <child link="left_shoulder_lift_link"/>
    <origin xyz="0 0.05 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.7" upper="1.7" effort="50" velocity="1.5"/>
  </joint>
  <link name="left_upper_arm_link">
    <visual><origin xyz="0.15 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.045" length="0.3"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0.15 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.045" length="0.3"/></geometry></collision>
    <inertial><mass value="1.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="left_upper_arm_roll_joint" type="revolute">
    <parent link="left_shoulder_lift_link"/>
    <child link="left_upper_arm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="50" velocity="1.5"/>
  </joint>
  <link name="left_elbow_flex_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
    <inertial><mass value="0.8"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="left_elbow_flex_joint" type="revolute">
    <parent link="left_upper_arm_link"/>
    <child link="left_elbow_flex_link"/>
    <origin xyz="0.30 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="2.4" effort="50" velocity="1.5"/>
  </joint>
  <link name="left_forearm_link">
    <visual><origin xyz="0.13 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.04" length="0.26"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0.13 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.04" length="0.26"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="left_forearm_roll_joint" type="revolute">
    <parent link="left_elbow_flex_link"/>
    <child link="left_forearm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="50" velocity="1.5"/>
  </joint>
  <link name="left_wrist_link">
    <visual><origin xyz="0.03 0 0" rpy="0 0 0"/><geometry><box size="0.07 0.08 0.06"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.03 0 0" rpy="0 0 0"/><geometry><box size="0.07 0.08 0.06"/></geometry></collision>
    <inertial><mass value="0.4"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="left_wrist_flex_joint" type="revolute">
    <parent link="left_forearm_link"/>
    <child link="left_wrist_link"/>
    <origin xyz="0.26 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="50" velocity="1.5"/>
  </joint>
  <link name="left_finger_a_link">
    <visual><origin xyz="0.045 0 0" rpy="0 0 0"/><geometry><box size="0.09 0.015 0.03"/></geometry><material name="accent"/></visual>
    <collision><origin xyz="0.045 0 0" rpy="0 0 0"/><geometry><box size="0.09 0.015 0.03"/></geometry></collision>
    <inertial><mass value="0.1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="left_gripper_joint" type="prismatic">
    <parent link="left_wrist_link"/>
    <child link="left_finger_a_link"/>
    <origin xyz="0.065 0.01 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.06" effort="50" velocity="0.1"/>
  </joint>
  <link name="left_finger_b_link">
    <visual><origin xyz="0.045 0 0" rpy="0 0 0"/><geometry><box size="0.09 0.015 0.03"/></geometry><material name="accent"/></visual>
    <collision><origin xyz="0.045 0 0" rpy="0 0 0"/><geometry><box size="0.09 0.015 0.03"/></geometry></collision>
    <inertial><mass value="0.1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="left_gripper_mimic_joint" type="prismatic">
    <parent link="left_wrist_link"/>
    <child link="left_finger_b_link"/>
    <origin xyz="0.065 -0.01 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.06" upper="0.0" effort="50" velocity="1.5"/>
    <mimic joint="left_gripper_joint" multiplier="-1" offset="0"/>
  </joint>
  <link name="left_tool_link">
    <inertial><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="left_tool_joint" type="fixed">
    <parent link="left_wrist_link"/>
    <child link="left_tool_link"/>
    <origin xyz="0.11 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right_shoulder_pan_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.08"/></geometry><material name="accent"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.08"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="right_shoulder_pan_joint" type="revolute">
    <parent link="torso_link"/>
    <child link="right_shoulder_pan_link"/>
    <origin xyz="0 -0.23 0.52" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7" upper="1.7" effort="50" velocity="1.5"/>
  </joint>
  <link name="right_shoulder_lift_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="right_shoulder_lift_joint" type="revolute">
    <parent link="right_shoulder_pan_link"/>
    <child link="right_shoulder_lift_link"/>
    <origin xyz="0 -0.05 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.7" upper="1.7" effort="50" velocity="1.5"/>
  </joint>
  <link name="right_upper_arm_link">
    <visual><origin xyz="0.15 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.045" length="0.3"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0.15 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.045" length="0.3"/></geometry></collision>
    <inertial><mass value="1.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="right_upper_arm_roll_joint" type="revolute">
    <parent link="right_shoulder_lift_link"/>
    <child link="right_upper_arm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="50" velocity="1.5"/>
  </joint>
  <link name="right_elbow_flex_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
    <inertial><mass value="0.8"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="right_elbow_flex_joint" type="revolute">
    <parent link="right_upper_arm_link"/>
    <child link="right_elbow_flex_link"/>
    <origin xyz="0.30 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="2.4" effort="50" velocity="1.5"/>
  </joint>
  <link name="right_forearm_link">
    <visual><origin xyz="0.13 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.04" length="0.26"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0.13 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.04" length="0.26"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="right_forearm_roll_joint" type="revolute">
    <parent link="right_elbow_flex_link"/>
    <child link="right_forearm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="50" velocity="1.5"/>
  </joint>
  <link name="right_wrist_link">
    <visual><origin xyz="0.03 0 0" rpy="0 0 0"/><geometry><box size="0.07 0.08 0.06"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.03 0 0" rpy="0 0 0"/><geometry><box size="0.07 0.08 0.06"/></geometry></collision>
    <inertial><mass value="0.4"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="right_wrist_flex_joint" type="revolute">
    <parent link="right_forearm_link"/>
    <child link="right_wrist_link"/>
    <origin xyz="0.26 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="50" velocity="1.5"/>
  </joint>
  <link name="right_finger_a_link">
    <visual><origin xyz="0.045 0 0" rpy="0 0 0"/><geometry><box size="0.09 0.015 0.03"/></geometry><material name="accent"/></visual>
    <collision><origin xyz="0.045 0 0" rpy="0 0 0"/><geometry><box size="0.09 0.015 0.03"/></geometry></collision>
    <inertial><mass value="0.1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="right_gripper_joint" type="prismatic">
    <parent link="right_wrist_link"/>
    <child link="right_finger_a_link"/>
    <origin xyz="0.065 0.01 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.06" effort="50" velocity="0.1"/>
  </joint>
  <link name="right_finger_b_link">
    <visual><origin xyz="0.045 0 0" rpy="0 0 0"/><geometry><box size="0.09 0.015 0.03"/></geometry><material name="accent"/></visual>
    <collision><origin xyz="0.045 0 0" rpy="0 0 0"/><geometry><box size="0.09 0.015 0.03"/></geometry></collision>
    <inertial><mass value="0.1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="right_gripper_mimic_joint" type="prismatic">
    <parent link="right_wrist_link"/>
    <child link="right_finger_b_link"/>
    <origin xyz="0.065 -0.01 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.06" upper="0.0" effort="50" velocity="1.5"/>
    <mimic joint="right_gripper_joint" multiplier="-1" offset="0"/>
  </joint>
  <link name="right_tool_link">
    <inertial><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="right_tool_joint" type="fixed">
    <parent link="right_wrist_link"/>
    <child link="right_tool_link"/>
    <origin xyz="0.11 0 0" rpy="0 0 0"/>
  </joint>
</robot>
