<?xml version="1.0"?>
<!-- A PR2-like parallel-jaw gripper for the rubikbot pybullet backend (our own model).
     Frame: x = heading h (the direction the gripper points), y = pinch axis p, z = t = h x p.
     The base origin is the point midway between the pads (the pre-touch frame G of
     rubikbot/sensing/pretouch.py); the palm sits behind it along -x. Each finger slides along y on a
     prismatic joint whose position is the distance of its pad's inner face from the centre line, so
     both fingers take the same command. Only the pads and the palm collide. Inertias are those of the
     boxes (no unit inertias), and the two fingers are exact mirror images.
     The pad size is rewritten at load time from the robot profile (error_model.pad_mm). -->
<robot name="rubikbot_parallel_gripper">
  <link name="palm">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0012" ixy="0" ixz="0" iyy="0.0012" iyz="0" izz="0.0012"/>
    </inertial>
    <visual>
      <origin xyz="-0.085 0 0"/>
      <geometry><box size="0.05 0.11 0.05"/></geometry>
      <material name="grey"><color rgba="0.55 0.57 0.6 1"/></material>
    </visual>
    <collision>
      <origin xyz="-0.085 0 0"/>
      <geometry><box size="0.05 0.11 0.05"/></geometry>
    </collision>
  </link>
  <link name="finger_pos">
    <inertial>
      <origin xyz="-0.025 0.004 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual>
      <origin xyz="-0.03 0.0055 0"/>
      <geometry><box size="0.07 0.005 0.016"/></geometry>
      <material name="dark"><color rgba="0.2 0.2 0.22 1"/></material>
    </visual>
    <visual name="pad">
      <origin xyz="0 0.0015 0"/>
      <geometry><box size="0.014 0.003 0.014"/></geometry>
      <material name="pad"><color rgba="0.75 0.1 0.1 1"/></material>
    </visual>
    <collision name="pad">
      <origin xyz="0 0.0015 0"/>
      <geometry><box size="0.014 0.003 0.014"/></geometry>
    </collision>
  </link>
  <link name="finger_neg">
    <inertial>
      <origin xyz="-0.025 -0.004 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual>
      <origin xyz="-0.03 -0.0055 0"/>
      <geometry><box size="0.07 0.005 0.016"/></geometry>
      <material name="dark"><color rgba="0.2 0.2 0.22 1"/></material>
    </visual>
    <visual name="pad">
      <origin xyz="0 -0.0015 0"/>
      <geometry><box size="0.014 0.003 0.014"/></geometry>
      <material name="pad"><color rgba="0.75 0.1 0.1 1"/></material>
    </visual>
    <collision name="pad">
      <origin xyz="0 -0.0015 0"/>
      <geometry><box size="0.014 0.003 0.014"/></geometry>
    </collision>
  </link>
  <joint name="jaw_pos" type="prismatic">
    <parent link="palm"/>
    <child link="finger_pos"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.06" effort="60" velocity="0.2"/>
  </joint>
  <joint name="jaw_neg" type="prismatic">
    <parent link="palm"/>
    <child link="finger_neg"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.06" effort="60" velocity="0.2"/>
  </joint>
</robot>
