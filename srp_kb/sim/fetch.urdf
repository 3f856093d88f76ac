<?xml version="1.0"?>
<!--
  Fetch mobile manipulator, primitive-geometry model for srp (pybullet).

  Kinematics (joint tree, link and joint names, origins, axes, limits, efforts, velocities,
  damping), masses, centres of mass and inertias are the published numbers of Fetch Robotics'
  fetch_description (ZebraDevs/fetch_ros, formerly fetchrobotics/fetch_ros, robots/fetch.urdf,
  v0.8.3; licence CC BY-NC-SA 4.0), as compiled in reference/fetch_kinematics.md.
  Credit: Fetch Robotics, Inc. No file of theirs is copied here: no meshes, no URDF text.
  Geometry is our own: boxes, cylinders and spheres sized from the bounding boxes of the
  collision meshes. Additions, not in fetch.urdf: four frictionless sphere casters at the
  spots fetch_gazebo uses, and tiny inertials on the massless camera frame links.
  The base is meant to be loaded as a fixed (kinematic) base and moved with
  resetBasePositionAndOrientation; the two fingers are driven as one opening.
-->
<robot name="fetch">
  <material name="grey"><color rgba="0.60 0.60 0.62 1"/></material>
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="blue"><color rgba="0.10 0.35 0.70 1"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.17 1"/></material>
  <material name="red"><color rgba="0.8 0.1 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="-0.0036 0 0.0014" rpy="0 0 0"/>
      <mass value="70.13"/>
      <inertia ixx="1.225" ixy="0.0099" ixz="0.0062" iyy="1.285" iyz="-0.0034" izz="0.987"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.197" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2800" length="0.3240"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.197" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2800" length="0.3240"/></geometry>
    </collision>
    <contact>
      <lateral_friction value="0.1"/>
    </contact>
  </link>
  <link name="r_wheel_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.354"/>
      <inertia ixx="0.0045" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0045"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.0603" length="0.0896"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.0603" length="0.0896"/></geometry>
    </collision>
    <contact>
      <lateral_friction value="10.0"/>
    </contact>
  </link>
  <joint name="r_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="r_wheel_link"/>
    <origin xyz="0.0012914 -0.18738 0.055325" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.85" velocity="17.4"/>
  </joint>
  <link name="l_wheel_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.354"/>
      <inertia ixx="0.0045" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0045"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.0603" length="0.0896"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.0603" length="0.0896"/></geometry>
    </collision>
    <contact>
      <lateral_friction value="10.0"/>
    </contact>
  </link>
  <joint name="l_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="l_wheel_link"/>
    <origin xyz="0.0012914 0.18738 0.055325" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.85" velocity="17.4"/>
  </joint>
  <!-- caster as in fetch_gazebo (not in fetch.urdf) -->
  <link name="fr_caster_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0601"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0601"/></geometry>
    </collision>
    <contact>
      <lateral_friction value="0.01"/>
    </contact>
  </link>
  <joint name="fr_caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="fr_caster_link"/>
    <origin xyz="0.15 -0.12 0.055325" rpy="0 0 0"/>
  </joint>
  <!-- caster as in fetch_gazebo (not in fetch.urdf) -->
  <link name="fl_caster_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0601"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0601"/></geometry>
    </collision>
    <contact>
      <lateral_friction value="0.01"/>
    </contact>
  </link>
  <joint name="fl_caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="fl_caster_link"/>
    <origin xyz="0.15 0.12 0.055325" rpy="0 0 0"/>
  </joint>
  <!-- caster as in fetch_gazebo (not in fetch.urdf) -->
  <link name="br_caster_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0601"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0601"/></geometry>
    </collision>
    <contact>
      <lateral_friction value="0.01"/>
    </contact>
  </link>
  <joint name="br_caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="br_caster_link"/>
    <origin xyz="-0.2 -0.12 0.055325" rpy="0 0 0"/>
  </joint>
  <!-- caster as in fetch_gazebo (not in fetch.urdf) -->
  <link name="bl_caster_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0601"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0601"/></geometry>
    </collision>
    <contact>
      <lateral_friction value="0.01"/>
    </contact>
  </link>
  <joint name="bl_caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="bl_caster_link"/>
    <origin xyz="-0.2 0.12 0.055325" rpy="0 0 0"/>
  </joint>
  <link name="torso_fixed_link">
    <inertial>
      <origin xyz="-0.0722 0.0057 0.2656" rpy="0 0 0"/>
      <mass value="13.28"/>
      <inertia ixx="0.3861" ixy="0.0015" ixz="-0.0102" iyy="0.3388" iyz="0.0117" izz="0.1018"/>
    </inertial>
    <visual>
      <origin xyz="-0.1000 0.0000 0.2120" rpy="0 0 0"/>
      <geometry><box size="0.1360 0.3100 0.4620"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="-0.1000 0.0000 0.2120" rpy="0 0 0"/>
      <geometry><box size="0.1360 0.3100 0.4620"/></geometry>
    </collision>
  </link>
  <joint name="torso_fixed_joint" type="fixed">
    <parent link="base_link"/>
    <child link="torso_fixed_link"/>
    <origin xyz="-0.086875 0 0.377425" rpy="0 0 0"/>
  </joint>
  <link name="estop_link">
    <inertial>
      <origin xyz="0.002435 -0.003306 0.006651" rpy="0 0 0"/>
      <mass value="0.001961"/>
      <inertia ixx="3.028e-07" ixy="-1.586e-08" ixz="3.166e-08" iyy="2.933e-07" iyz="-4.288e-08" izz="2.285e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0200" length="0.0200"/></geometry>
      <material name="red"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0200" length="0.0200"/></geometry>
    </collision>
  </link>
  <joint name="estop_joint" type="fixed">
    <parent link="base_link"/>
    <child link="estop_link"/>
    <origin xyz="-0.12465 0.23892 0.31127" rpy="1.5708 0 0"/>
  </joint>
  <link name="laser_link">
    <inertial>
      <origin xyz="-0.03062 0.0007092 0.0552" rpy="0 0 0"/>
      <mass value="0.008336"/>
      <inertia ixx="1.019e-06" ixy="-5.884e-08" ixz="7.839e-08" iyy="5.1e-07" iyz="-7.127e-09" izz="1.283e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0300" length="0.0500"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0300" length="0.0500"/></geometry>
    </collision>
  </link>
  <joint name="laser_joint" type="fixed">
    <parent link="base_link"/>
    <child link="laser_link"/>
    <origin xyz="0.235 0 0.2878" rpy="3.14159265359 0 0"/>
  </joint>
  <link name="torso_lift_link">
    <inertial>
      <origin xyz="-0.0013 -0.0009 0.2935" rpy="0 0 0"/>
      <mass value="10.78"/>
      <inertia ixx="0.3354" ixy="0" ixz="-0.0162" iyy="0.3354" iyz="-0.0006" izz="0.0954"/>
    </inertial>
    <visual>
      <origin xyz="-0.0065 0.0000 0.3160" rpy="0 0 0"/>
      <geometry><box size="0.3570 0.3420 0.5740"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="-0.0065 0.0000 0.3160" rpy="0 0 0"/>
      <geometry><box size="0.3570 0.3420 0.5740"/></geometry>
    </collision>
  </link>
  <joint name="torso_lift_joint" type="prismatic">
    <parent link="base_link"/>
    <child link="torso_lift_link"/>
    <origin xyz="-0.086875 0 0.37743" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.38615" effort="450.0" velocity="0.1"/>
    <dynamics damping="100.0"/>
  </joint>
  <link name="bellows_link">
    <inertial>
      <origin xyz="0.01913 0 -0.1349" rpy="0 0 0"/>
      <mass value="0.1694"/>
      <inertia ixx="0.003312" ixy="0" ixz="-5.386e-08" iyy="0.001744" iyz="0" izz="0.001694"/>
    </inertial>
    <visual>
      <origin xyz="0.0050 0.0000 -0.1345" rpy="0 0 0"/>
      <geometry><box size="0.0760 0.2980 0.3270"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.0050 0.0000 -0.1345" rpy="0 0 0"/>
      <geometry><box size="0.0760 0.2980 0.3270"/></geometry>
    </collision>
  </link>
  <joint name="bellows_joint" type="prismatic">
    <parent link="torso_lift_link"/>
    <child link="bellows_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="0.4" effort="5.0" velocity="0.1"/>
  </joint>
  <link name="bellows_link2">
    <inertial>
      <origin xyz="0.01913 0 -0.1349" rpy="0 0 0"/>
      <mass value="0.1694"/>
      <inertia ixx="0.003312" ixy="0" ixz="-5.386e-08" iyy="0.001744" iyz="0" izz="0.001694"/>
    </inertial>
    <visual>
      <origin xyz="0.0050 0.0000 -0.1345" rpy="0 0 0"/>
      <geometry><box size="0.0760 0.2980 0.3270"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.0050 0.0000 -0.1345" rpy="0 0 0"/>
      <geometry><box size="0.0760 0.2980 0.3270"/></geometry>
    </collision>
  </link>
  <joint name="bellows_joint2" type="fixed">
    <parent link="torso_lift_link"/>
    <child link="bellows_link2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="head_pan_link">
    <inertial>
      <origin xyz="0.0321 0.0161 0.039" rpy="0 0 0"/>
      <mass value="2.256"/>
      <inertia ixx="0.0129" ixy="0.0002" ixz="0.0007" iyy="0.0095" iyz="0" izz="0.0184"/>
    </inertial>
    <visual>
      <origin xyz="0.0365 0.0000 0.0550" rpy="0 0 0"/>
      <geometry><box size="0.3230 0.2860 0.1160"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.0365 0.0000 0.0550" rpy="0 0 0"/>
      <geometry><box size="0.3230 0.2860 0.1160"/></geometry>
    </collision>
  </link>
  <joint name="head_pan_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="head_pan_link"/>
    <origin xyz="0.053125 0 0.603001417713939" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57" upper="1.57" effort="0.32" velocity="1.57"/>
  </joint>
  <link name="head_tilt_link">
    <inertial>
      <origin xyz="0.0081 0.0025 0.0113" rpy="0 0 0"/>
      <mass value="0.9087"/>
      <inertia ixx="0.0061" ixy="0" ixz="0.0002" iyy="0.0014" iyz="-0.0001" izz="0.0061"/>
    </inertial>
    <visual>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0 0"/>
      <geometry><box size="0.1100 0.2100 0.1100"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0 0"/>
      <geometry><box size="0.1100 0.2100 0.1100"/></geometry>
    </collision>
  </link>
  <joint name="head_tilt_joint" type="revolute">
    <parent link="head_pan_link"/>
    <child link="head_tilt_link"/>
    <origin xyz="0.14253 0 0.057999" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.76" upper="1.45" effort="0.68" velocity="1.57"/>
  </joint>
  <link name="head_camera_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="head_camera_joint" type="fixed">
    <parent link="head_tilt_link"/>
    <child link="head_camera_link"/>
    <origin xyz="0.055 0 0.0225" rpy="0 0 0"/>
  </joint>
  <link name="head_camera_rgb_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="head_camera_rgb_joint" type="fixed">
    <parent link="head_camera_link"/>
    <child link="head_camera_rgb_frame"/>
    <origin xyz="0 0.02 0" rpy="0 0 0"/>
  </joint>
  <link name="head_camera_rgb_optical_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="head_camera_rgb_optical_joint" type="fixed">
    <parent link="head_camera_rgb_frame"/>
    <child link="head_camera_rgb_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.57079632679 0 -1.57079632679"/>
  </joint>
  <link name="head_camera_depth_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="head_camera_depth_joint" type="fixed">
    <parent link="head_camera_link"/>
    <child link="head_camera_depth_frame"/>
    <origin xyz="0 0.045 0" rpy="0 0 0"/>
  </joint>
  <link name="head_camera_depth_optical_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="head_camera_depth_optical_joint" type="fixed">
    <parent link="head_camera_depth_frame"/>
    <child link="head_camera_depth_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.57079632679 0 -1.57079632679"/>
  </joint>
  <link name="shoulder_pan_link">
    <inertial>
      <origin xyz="0.0927 -0.0056 0.0564" rpy="0 0 0"/>
      <mass value="2.559"/>
      <inertia ixx="0.0043" ixy="-0.0001" ixz="0.001" iyy="0.0087" iyz="-0.0001" izz="0.0087"/>
    </inertial>
    <visual>
      <origin xyz="0.0630 -0.0115 0.0365" rpy="0 0 0"/>
      <geometry><box size="0.2300 0.1270 0.1690"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.0630 -0.0115 0.0365" rpy="0 0 0"/>
      <geometry><box size="0.2300 0.1270 0.1690"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="shoulder_pan_link"/>
    <origin xyz="0.119525 0 0.34858" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6056" upper="1.6056" effort="33.82" velocity="1.256"/>
    <dynamics damping="1.0"/>
  </joint>
  <link name="shoulder_lift_link">
    <inertial>
      <origin xyz="0.1432 0.0072 -0.0001" rpy="0 0 0"/>
      <mass value="2.662"/>
      <inertia ixx="0.0028" ixy="-0.0021" ixz="0" iyy="0.0111" iyz="0" izz="0.0112"/>
    </inertial>
    <visual>
      <origin xyz="0.0560 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.0520" length="0.2320"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0.0560 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.0520" length="0.2320"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_pan_link"/>
    <child link="shoulder_lift_link"/>
    <origin xyz="0.117 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.221" upper="1.518" effort="131.76" velocity="1.454"/>
    <dynamics damping="1.0"/>
  </joint>
  <link name="upperarm_roll_link">
    <inertial>
      <origin xyz="0.1165 0.0014 0" rpy="0 0 0"/>
      <mass value="2.331"/>
      <inertia ixx="0.0019" ixy="-0.0001" ixz="0" iyy="0.0045" iyz="0" izz="0.0047"/>
    </inertial>
    <visual>
      <origin xyz="0.0685 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.0520" length="0.2330"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.0685 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.0520" length="0.2330"/></geometry>
    </collision>
  </link>
  <joint name="upperarm_roll_joint" type="continuous">
    <parent link="shoulder_lift_link"/>
    <child link="upperarm_roll_link"/>
    <origin xyz="0.219 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="76.94" velocity="1.571"/>
    <dynamics damping="5.0"/>
  </joint>
  <link name="elbow_flex_link">
    <inertial>
      <origin xyz="0.1279 0.0073 0" rpy="0 0 0"/>
      <mass value="2.13"/>
      <inertia ixx="0.0024" ixy="-0.0016" ixz="0" iyy="0.0082" iyz="0" izz="0.0084"/>
    </inertial>
    <visual>
      <origin xyz="0.0570 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.0520" length="0.2180"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0.0570 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.0520" length="0.2180"/></geometry>
    </collision>
  </link>
  <joint name="elbow_flex_joint" type="revolute">
    <parent link="upperarm_roll_link"/>
    <child link="elbow_flex_link"/>
    <origin xyz="0.133 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.251" upper="2.251" effort="66.18" velocity="1.521"/>
    <dynamics damping="1.0"/>
  </joint>
  <link name="forearm_roll_link">
    <inertial>
      <origin xyz="0.1097 -0.0266 0" rpy="0 0 0"/>
      <mass value="1.656"/>
      <inertia ixx="0.0016" ixy="-0.0003" ixz="0" iyy="0.003" iyz="0" izz="0.0035"/>
    </inertial>
    <visual>
      <origin xyz="0.0725 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.0520" length="0.2090"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.0725 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.0520" length="0.2090"/></geometry>
    </collision>
  </link>
  <joint name="forearm_roll_joint" type="continuous">
    <parent link="elbow_flex_link"/>
    <child link="forearm_roll_link"/>
    <origin xyz="0.197 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="29.35" velocity="1.571"/>
    <dynamics damping="5.0"/>
  </joint>
  <link name="wrist_flex_link">
    <inertial>
      <origin xyz="0.0882 0.0009 -0.0001" rpy="0 0 0"/>
      <mass value="1.725"/>
      <inertia ixx="0.0018" ixy="-0.0001" ixz="0" iyy="0.0042" iyz="0" izz="0.0042"/>
    </inertial>
    <visual>
      <origin xyz="0.0325 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.0520" length="0.1690"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0.0325 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.0520" length="0.1690"/></geometry>
    </collision>
  </link>
  <joint name="wrist_flex_joint" type="revolute">
    <parent link="forearm_roll_link"/>
    <child link="wrist_flex_link"/>
    <origin xyz="0.1245 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.16" upper="2.16" effort="25.7" velocity="2.268"/>
    <dynamics damping="1.0"/>
  </joint>
  <link name="wrist_roll_link">
    <inertial>
      <origin xyz="0.0095 0.0004 -0.0002" rpy="0 0 0"/>
      <mass value="0.1354"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="-0.0015 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.0520" length="0.0430"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="-0.0015 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.0520" length="0.0430"/></geometry>
    </collision>
  </link>
  <joint name="wrist_roll_joint" type="continuous">
    <parent link="wrist_flex_link"/>
    <child link="wrist_roll_link"/>
    <origin xyz="0.1385 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="7.36" velocity="2.268"/>
    <dynamics damping="5.0"/>
  </joint>
  <!-- palm; its origin is the grasp point between the finger pads -->
  <link name="gripper_link">
    <inertial>
      <origin xyz="-0.09 -0.0001 -0.0017" rpy="0 0 0"/>
      <mass value="1.518"/>
      <inertia ixx="0.0013" ixy="0" ixz="0" iyy="0.0019" iyz="0" izz="0.0024"/>
    </inertial>
    <visual>
      <origin xyz="-0.0930 0.0000 0.0000" rpy="0 0 0"/>
      <geometry><box size="0.1220 0.1260 0.0800"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="-0.0930 0.0000 0.0000" rpy="0 0 0"/>
      <geometry><box size="0.1220 0.1260 0.0800"/></geometry>
    </collision>
    <contact>
      <lateral_friction value="1.0"/>
    </contact>
  </link>
  <joint name="gripper_axis" type="fixed">
    <parent link="wrist_roll_link"/>
    <child link="gripper_link"/>
    <origin xyz="0.16645 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <!-- finger pad 0.060 x 0.014 x 0.026; inertia patched (the canonical one is degenerate) -->
  <link name="r_gripper_finger_link">
    <inertial>
      <origin xyz="-0.01 0 0" rpy="0 0 0"/>
      <mass value="0.0798"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <origin xyz="0.001 -0.0086 0" rpy="0 0 0"/>
      <geometry><box size="0.0600 0.0144 0.0264"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.001 -0.0086 0" rpy="0 0 0"/>
      <geometry><box size="0.0600 0.0144 0.0264"/></geometry>
    </collision>
    <contact>
      <lateral_friction value="2.0"/>
    </contact>
  </link>
  <joint name="r_gripper_finger_joint" type="prismatic">
    <parent link="gripper_link"/>
    <child link="r_gripper_finger_link"/>
    <origin xyz="0 0.015425 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.05" effort="60" velocity="0.05"/>
    <dynamics damping="100.0"/>
  </joint>
  <!-- finger pad 0.060 x 0.014 x 0.026; inertia patched (the canonical one is degenerate) -->
  <link name="l_gripper_finger_link">
    <inertial>
      <origin xyz="-0.01 0 0" rpy="0 0 0"/>
      <mass value="0.0798"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <origin xyz="0.001 0.0086 0" rpy="0 0 0"/>
      <geometry><box size="0.0600 0.0144 0.0264"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.001 0.0086 0" rpy="0 0 0"/>
      <geometry><box size="0.0600 0.0144 0.0264"/></geometry>
    </collision>
    <contact>
      <lateral_friction value="2.0"/>
    </contact>
  </link>
  <joint name="l_gripper_finger_joint" type="prismatic">
    <parent link="gripper_link"/>
    <child link="l_gripper_finger_link"/>
    <origin xyz="0 -0.015425 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.05" effort="60" velocity="0.05"/>
    <dynamics damping="100.0"/>
  </joint>
</robot>
