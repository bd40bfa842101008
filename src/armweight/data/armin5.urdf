<?xml version="1.0"?>
<!-- An ARMin-like 5-DoF arm exoskeleton for armweight (dimensions plausible, not ARMin's own):
     horizontal shoulder abduction/adduction, shoulder elevation, internal/external rotation,
     elbow flexion/extension, pronation/supination (Just et al. 2020). SI units, radians.
     Zero pose: upper arm and forearm straight forward (+x), horizontal; z is up. -->
<robot name="armin5">
  <link name="base"/>
  <link name="shoulder_yaw_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="shoulder_pitch_link">
    <inertial><origin xyz="0.05 0 0"/><mass value="1.5"/><inertia ixx="0.008" iyy="0.008" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="upper_arm_link">
    <inertial><origin xyz="0.15 0 0.06"/><mass value="1.8"/><inertia ixx="0.005" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="forearm_link">
    <inertial><origin xyz="0.10 0 0.05"/><mass value="0.9"/><inertia ixx="0.002" iyy="0.008" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="wrist_link">
    <inertial><origin xyz="0.15 0 0.04"/><mass value="0.6"/><inertia ixx="0.001" iyy="0.004" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="ua_cuff"/>
  <link name="ua_segment"/>
  <link name="fa_cuff"/>
  <link name="fa_segment"/>

  <!-- Horizontal abduction/adduction: about the vertical axis through the shoulder. -->
  <joint name="shoulder_abduction" type="revolute">
    <parent link="base"/><child link="shoulder_yaw_link"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.6" upper="1.6" effort="60" velocity="3"/>
  </joint>
  <!-- Elevation: about a horizontal axis; positive lifts the arm. -->
  <joint name="shoulder_elevation" type="revolute">
    <parent link="shoulder_yaw_link"/><child link="shoulder_pitch_link"/>
    <origin xyz="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-1.6" upper="1.6" effort="60" velocity="3"/>
  </joint>
  <!-- Internal/external rotation: about the upper arm's long axis. -->
  <joint name="shoulder_rotation" type="revolute">
    <parent link="shoulder_pitch_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.6" upper="1.6" effort="40" velocity="3"/>
  </joint>
  <!-- Elbow flexion/extension, 0.30 m from the shoulder centre. -->
  <joint name="elbow_flexion" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="0.30 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.4" effort="30" velocity="3"/>
  </joint>
  <!-- Pronation/supination: about the forearm's long axis. -->
  <joint name="pronation" type="revolute">
    <parent link="forearm_link"/><child link="wrist_link"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.6" upper="1.6" effort="10" velocity="3"/>
  </joint>

  <!-- Cuffs: the origins of the force/torque sensor frames, on the arm's surface. -->
  <joint name="ua_cuff_mount" type="fixed">
    <parent link="upper_arm_link"/><child link="ua_cuff"/><origin xyz="0.15 0 0.06"/>
  </joint>
  <joint name="fa_cuff_mount" type="fixed">
    <parent link="wrist_link"/><child link="fa_cuff"/><origin xyz="0.14 0 0.045"/>
  </joint>
  <!-- Segment frames: origin at the human joint centre, x along the segment. -->
  <joint name="ua_segment_mount" type="fixed">
    <parent link="upper_arm_link"/><child link="ua_segment"/><origin xyz="0 0 0"/>
  </joint>
  <joint name="fa_segment_mount" type="fixed">
    <parent link="wrist_link"/><child link="fa_segment"/><origin xyz="0 0 0"/>
  </joint>
</robot>
