<?xml version="1.0"?>
<!--
  Three-axis (x, y, z) gantry version of the FPMC2013 rig, 5 m lines, z vertical under gravity:
  every axis is one channel of the paper's rig (two cylinders, two valves, two cross-coupled
  lines, one cascaded stiffness controller, fpmc2013 values).

  Frames (world: z up, gravity −z, metres):
  - x barrels along +x at world (-0.3375, 1.0, 0.3) (master) and (-0.3375, -0.25, 0.3) (slave),
    as in urdf/gantry_xy_5m.urdf; each x rod carries the y barrel 0.475 m along it, turned +90°
    about z (axis world +y); each y rod carries the z barrel 0.475 m along it and 0.1 m to world
    +x, pitched −90° so its axis is world +z (chamber 1 at the bottom, pushing up).
  - Every `*_slide` joint has origin 0 and its axis along the barrel's own +x: each joint
    coordinate IS the docs/model.md cylinder coordinate (0 … 0.275 m).
  - The slave tool (the box on the slave z rod's tip) is at world x = q_x + 0.2375,
    y = q_y + 0.3625 (centres), its top face at z = q_z + 0.73.
  Masses: x barrels 1.5 kg (fixed to the world), carried barrels 0.5 kg, rods 0.2 kg. Moving
  mass along x: 1.6 kg (x rod, y and z cylinders), along y 0.9 kg, along z 0.2 kg (the z rod
  with the tool). The z cylinders carry their rods' weight through the air: at rest the slave
  sits m_z·g/K_s below the master and the operator's hand holds both rods' weight
  (docs: README, "multi-axis").
  Gains: K_s is the paper's on every axis; K_p is lowered where the axis moves more than the
  paper's 0.2 kg (one-axis `linearize` with the same moving mass, sampled 1 ms): x at 0.3 V/bar
  gives 89.3° / 5.15 dB (the paper's 2.9 V/bar is unstable there), y at 0.5 V/bar 88.7° / 5.04 dB.
-->
<robot name="gantry_xyz_5m">
  <material name="glass"><color rgba="0.75 0.85 0.95 0.35"/></material>
  <material name="steel"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="handle"><color rgba="0.15 0.35 0.8 1"/></material>
  <material name="effector"><color rgba="0.85 0.3 0.15 1"/></material>

  <link name="world"/>

  <link name="master_x_barrel">
    <inertial>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="6.2500e-04" ixy="0" ixz="0" iyy="2.0313e-02" iyz="0" izz="2.0313e-02"/>
    </inertial>
    <visual>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.05 0.05"/></geometry>
      <material name="glass"/>
    </visual>
    <collision>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.05 0.05"/></geometry>
    </collision>
  </link>
  <link name="master_x_rod">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="2.7e-3" iyz="0" izz="2.7e-3"/>
    </inertial>
    <visual>
      <origin xyz="-0.005 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0115" length="0.01"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.005" length="0.40"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <link name="master_y_barrel">
    <inertial>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="2.0833e-04" ixy="0" ixz="0" iyy="6.7708e-03" iyz="0" izz="6.7708e-03"/>
    </inertial>
    <visual>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.05 0.05"/></geometry>
      <material name="glass"/>
    </visual>
    <collision>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.05 0.05"/></geometry>
    </collision>
  </link>
  <link name="master_y_rod">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="2.7e-3" iyz="0" izz="2.7e-3"/>
    </inertial>
    <visual>
      <origin xyz="-0.005 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0115" length="0.01"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.005" length="0.40"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <link name="master_z_barrel">
    <inertial>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="2.0833e-04" ixy="0" ixz="0" iyy="6.7708e-03" iyz="0" izz="6.7708e-03"/>
    </inertial>
    <visual>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.05 0.05"/></geometry>
      <material name="glass"/>
    </visual>
    <collision>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.05 0.05"/></geometry>
    </collision>
  </link>
  <link name="master_z_rod">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="2.7e-3" iyz="0" izz="2.7e-3"/>
    </inertial>
    <visual>
      <origin xyz="-0.005 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0115" length="0.01"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.005" length="0.40"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="0.415 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.06 0.06"/></geometry>
      <material name="handle"/>
    </visual>
    <collision>
      <origin xyz="0.415 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.06 0.06"/></geometry>
    </collision>
  </link>
  <joint name="master_x_mount" type="fixed">
    <origin xyz="-0.3375 1.0 0.3" rpy="0 0 0"/>
    <parent link="world"/>
    <child link="master_x_barrel"/>
  </joint>
  <joint name="master_x_slide" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="master_x_barrel"/>
    <child link="master_x_rod"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.275" effort="100" velocity="2"/>
  </joint>
  <joint name="master_y_mount" type="fixed">
    <origin xyz="0.475 0 0" rpy="0 0 1.5707963267948966"/>
    <parent link="master_x_rod"/>
    <child link="master_y_barrel"/>
  </joint>
  <joint name="master_y_slide" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="master_y_barrel"/>
    <child link="master_y_rod"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.275" effort="100" velocity="2"/>
  </joint>
  <joint name="master_z_mount" type="fixed">
    <origin xyz="0.475 -0.1 0" rpy="0 -1.5707963267948966 0"/>
    <parent link="master_y_rod"/>
    <child link="master_z_barrel"/>
  </joint>
  <joint name="master_z_slide" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="master_z_barrel"/>
    <child link="master_z_rod"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.275" effort="100" velocity="2"/>
  </joint>
  <link name="slave_x_barrel">
    <inertial>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="6.2500e-04" ixy="0" ixz="0" iyy="2.0313e-02" iyz="0" izz="2.0313e-02"/>
    </inertial>
    <visual>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.05 0.05"/></geometry>
      <material name="glass"/>
    </visual>
    <collision>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.05 0.05"/></geometry>
    </collision>
  </link>
  <link name="slave_x_rod">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="2.7e-3" iyz="0" izz="2.7e-3"/>
    </inertial>
    <visual>
      <origin xyz="-0.005 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0115" length="0.01"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.005" length="0.40"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <link name="slave_y_barrel">
    <inertial>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="2.0833e-04" ixy="0" ixz="0" iyy="6.7708e-03" iyz="0" izz="6.7708e-03"/>
    </inertial>
    <visual>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.05 0.05"/></geometry>
      <material name="glass"/>
    </visual>
    <collision>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.05 0.05"/></geometry>
    </collision>
  </link>
  <link name="slave_y_rod">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="2.7e-3" iyz="0" izz="2.7e-3"/>
    </inertial>
    <visual>
      <origin xyz="-0.005 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0115" length="0.01"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.005" length="0.40"/></geometry>
      <material name="steel"/>
    </visual>
  </link>
  <link name="slave_z_barrel">
    <inertial>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="2.0833e-04" ixy="0" ixz="0" iyy="6.7708e-03" iyz="0" izz="6.7708e-03"/>
    </inertial>
    <visual>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.05 0.05"/></geometry>
      <material name="glass"/>
    </visual>
    <collision>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.05 0.05"/></geometry>
    </collision>
  </link>
  <link name="slave_z_rod">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="2.7e-3" iyz="0" izz="2.7e-3"/>
    </inertial>
    <visual>
      <origin xyz="-0.005 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0115" length="0.01"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.005" length="0.40"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="0.415 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.06 0.06"/></geometry>
      <material name="effector"/>
    </visual>
    <collision>
      <origin xyz="0.415 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.06 0.06"/></geometry>
    </collision>
  </link>
  <joint name="slave_x_mount" type="fixed">
    <origin xyz="-0.3375 -0.25 0.3" rpy="0 0 0"/>
    <parent link="world"/>
    <child link="slave_x_barrel"/>
  </joint>
  <joint name="slave_x_slide" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="slave_x_barrel"/>
    <child link="slave_x_rod"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.275" effort="100" velocity="2"/>
  </joint>
  <joint name="slave_y_mount" type="fixed">
    <origin xyz="0.475 0 0" rpy="0 0 1.5707963267948966"/>
    <parent link="slave_x_rod"/>
    <child link="slave_y_barrel"/>
  </joint>
  <joint name="slave_y_slide" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="slave_y_barrel"/>
    <child link="slave_y_rod"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.275" effort="100" velocity="2"/>
  </joint>
  <joint name="slave_z_mount" type="fixed">
    <origin xyz="0.475 -0.1 0" rpy="0 -1.5707963267948966 0"/>
    <parent link="slave_y_rod"/>
    <child link="slave_z_barrel"/>
  </joint>
  <joint name="slave_z_slide" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="slave_z_barrel"/>
    <child link="slave_z_rod"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.275" effort="100" velocity="2"/>
  </joint>

  <!--
    Pneumatic network: per axis the circuit of urdf/teleop_5m.urdf, with the axis letter in
    every name.
  -->
  <pneumatic_circuit parameters="fpmc2013">
    <gas temperature="293.15"/>
    <reservoir name="supply" pressure="701325"/>
    <reservoir name="exhaust" pressure="101325"/>
    <node name="m1x"/>
    <node name="m2x"/>
    <node name="s1x"/>
    <node name="s2x"/>
    <node name="m1y"/>
    <node name="m2y"/>
    <node name="s1y"/>
    <node name="s2y"/>
    <node name="m1z"/>
    <node name="m2z"/>
    <node name="s1z"/>
    <node name="s2z"/>
    <cylinder name="master_x" joint="master_x_slide" chamber1="m1x" chamber2="m2x"/>
    <cylinder name="slave_x" joint="slave_x_slide" chamber1="s1x" chamber2="s2x"/>
    <valve name="v1x" port="m1x" supply="supply" exhaust="exhaust"/>
    <valve name="v2x" port="m2x" supply="supply" exhaust="exhaust"/>
    <line name="l1x" from="m1x" to="s2x" length="5"/>
    <line name="l2x" from="m2x" to="s1x" length="5"/>
    <sensor name="xmx" type="position" cylinder="master_x"/>
    <sensor name="xsx" type="position" cylinder="slave_x"/>
    <sensor name="pm1x" type="pressure" node="m1x"/>
    <sensor name="pm2x" type="pressure" node="m2x"/>
    <controller name="stiffness_x" type="cascaded_stiffness" master_position="xmx" slave_position="xsx"
                pressure1="pm1x" pressure2="pm2x" valve1="v1x" valve2="v2x" kp="3e-6"/>
    <cylinder name="master_y" joint="master_y_slide" chamber1="m1y" chamber2="m2y"/>
    <cylinder name="slave_y" joint="slave_y_slide" chamber1="s1y" chamber2="s2y"/>
    <valve name="v1y" port="m1y" supply="supply" exhaust="exhaust"/>
    <valve name="v2y" port="m2y" supply="supply" exhaust="exhaust"/>
    <line name="l1y" from="m1y" to="s2y" length="5"/>
    <line name="l2y" from="m2y" to="s1y" length="5"/>
    <sensor name="xmy" type="position" cylinder="master_y"/>
    <sensor name="xsy" type="position" cylinder="slave_y"/>
    <sensor name="pm1y" type="pressure" node="m1y"/>
    <sensor name="pm2y" type="pressure" node="m2y"/>
    <controller name="stiffness_y" type="cascaded_stiffness" master_position="xmy" slave_position="xsy"
                pressure1="pm1y" pressure2="pm2y" valve1="v1y" valve2="v2y" kp="5e-6"/>
    <cylinder name="master_z" joint="master_z_slide" chamber1="m1z" chamber2="m2z"/>
    <cylinder name="slave_z" joint="slave_z_slide" chamber1="s1z" chamber2="s2z"/>
    <valve name="v1z" port="m1z" supply="supply" exhaust="exhaust"/>
    <valve name="v2z" port="m2z" supply="supply" exhaust="exhaust"/>
    <line name="l1z" from="m1z" to="s2z" length="5"/>
    <line name="l2z" from="m2z" to="s1z" length="5"/>
    <sensor name="xmz" type="position" cylinder="master_z"/>
    <sensor name="xsz" type="position" cylinder="slave_z"/>
    <sensor name="pm1z" type="pressure" node="m1z"/>
    <sensor name="pm2z" type="pressure" node="m2z"/>
    <controller name="stiffness_z" type="cascaded_stiffness" master_position="xmz" slave_position="xsz"
                pressure1="pm1z" pressure2="pm2z" valve1="v1z" valve2="v2z"/>
    <channel name="x" master="master_x" slave="slave_x" end_effector="slave_z_rod" controller="stiffness_x"/>
    <channel name="y" master="master_y" slave="slave_y" end_effector="slave_z_rod" controller="stiffness_y"/>
    <channel name="z" master="master_z" slave="slave_z" end_effector="slave_z_rod" controller="stiffness_z"/>
  </pneumatic_circuit>
</robot>
