<?xml version="1.0"?>
<!--
  Passive pneumatic teleoperation rig of Elmasry & Liermann (FPMC2013), one channel, 5 m lines.

  Frames (world: x along both cylinder axes, z up, metres):
  - Each barrel frame sits at the chamber-1 end of its bore: it is where the piston face is when
    the cylinder is fully retracted. The barrel box spans x = -0.0625 … 0.3375 in its own frame
    (0.40 m long, centred on mid-stroke 0.1375).
  - Each `*_slide` joint has origin 0 and axis +x, so the rod link frame is the piston face and
    the joint coordinate q IS the docs/model.md cylinder coordinate x: q = 0 fully retracted at the
    chamber-1 end, q = 0.275 m (the stroke) fully extended. Chamber-1 pressure pushes +q.
  - Rods run from the piston (x = 0) to x = 0.40 in the rod frame; the handle / end-effector
    box sits on the tip, x = 0.40 … 0.43 (rod frame), clear of the barrel (which ends at 0.3375)
    for every q >= 0. Rod shafts are visual only, so rod and barrel colliders never overlap.
  - Master barrel at world (-0.3375, +0.25, 0.3); slave barrel at world (-0.3375, -0.25, 0.3),
    so that each rod's centre of mass (0.2 m along the rod) is at world x = 0 at mid-stroke.
    Rapier stores positions in f32: near |x| = 0.34 m one ulp is 3e-8 m, and a slowly moving
    body's per-step displacement is rounded to it, a systematic velocity error of several % for
    the sub-millimetre motions of small-signal tests. Near x = 0 the rounding is negligible.
    Slave end-effector front (+x) face, world x:  face_x = q_slave + 0.0925
    (0.0925 m retracted, 0.3675 m fully extended), at y = -0.25, z = 0.3; the face is
    0.06 × 0.06 m. Master handle front face, world x: q_master + 0.0925, at y = +0.25, z = 0.3.
  Masses: barrels 1.5 kg (fixed to the world, the value does not matter); rods 0.2 kg, the
  fpmc2013 piston-assembly mass assumption (piston, rod and end effector). Inertias are those of
  the boxes / slender rods of these sizes.
-->
<robot name="teleop_5m_thermal">
  <material name="glass"><color rgba="0.75 0.85 0.95 0.35"/></material>
  <material name="steel"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="handle"><color rgba="0.15 0.35 0.8 1"/></material>
  <material name="effector"><color rgba="0.85 0.3 0.15 1"/></material>

  <link name="world"/>

  <link name="master_barrel">
    <inertial>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="6.25e-4" ixy="0" ixz="0" iyy="0.0203125" iyz="0" izz="0.0203125"/>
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

  <link name="master_rod">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="2.7e-3" iyz="0" izz="2.7e-3"/>
    </inertial>
    <!-- piston disc (inside the bore) -->
    <visual>
      <origin xyz="-0.005 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0115" length="0.01"/></geometry>
      <material name="steel"/>
    </visual>
    <!-- rod shaft, x = 0 … 0.40 -->
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.005" length="0.40"/></geometry>
      <material name="steel"/>
    </visual>
    <!-- handle the operator grips, x = 0.40 … 0.43 -->
    <visual>
      <origin xyz="0.415 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.04 0.04"/></geometry>
      <material name="handle"/>
    </visual>
    <collision>
      <origin xyz="0.415 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.04 0.04"/></geometry>
    </collision>
  </link>

  <link name="slave_barrel">
    <inertial>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="6.25e-4" ixy="0" ixz="0" iyy="0.0203125" iyz="0" izz="0.0203125"/>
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

  <link name="slave_rod">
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
    <!-- end effector, x = 0.40 … 0.43: its +x face (face_x = q + 0.43 in world) senses contact -->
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

  <joint name="master_mount" type="fixed">
    <origin xyz="-0.3375 0.25 0.3" rpy="0 0 0"/>
    <parent link="world"/>
    <child link="master_barrel"/>
  </joint>

  <joint name="master_slide" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="master_barrel"/>
    <child link="master_rod"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.275" effort="100" velocity="2"/>
  </joint>

  <joint name="slave_mount" type="fixed">
    <origin xyz="-0.3375 -0.25 0.3" rpy="0 0 0"/>
    <parent link="world"/>
    <child link="slave_barrel"/>
  </joint>

  <joint name="slave_slide" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="slave_barrel"/>
    <child link="slave_rod"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.275" effort="100" velocity="2"/>
  </joint>

  <!--
    Pneumatic network (docs/model.md): valves at the master; line 1 joins master chamber 1 (m1) to
    slave chamber 2 (s2), line 2 joins master chamber 2 (m2) to slave chamber 1 (s1), so the
    slave follows the master in the same direction. Line volume is lumped at the slave end
    (lump="to", the default). Unstated values take the fpmc2013 set.
  -->
  <pneumatic_circuit parameters="fpmc2013">
    <gas temperature="293.15"/>
    <reservoir name="supply" pressure="701325"/>
    <reservoir name="exhaust" pressure="101325"/>
    <node name="m1"/>
    <node name="m2"/>
    <node name="s1"/>
    <node name="s2"/>
    <cylinder name="master" joint="master_slide" chamber1="m1" chamber2="m2" thermal="energy" heat_transfer="20"/>
    <cylinder name="slave" joint="slave_slide" chamber1="s1" chamber2="s2"/>
    <valve name="v1" port="m1" supply="supply" exhaust="exhaust"/>
    <valve name="v2" port="m2" supply="supply" exhaust="exhaust"/>
    <line name="l1" from="m1" to="s2" length="5"/>
    <line name="l2" from="m2" to="s1" length="5"/>
    <sensor name="xm" type="position" cylinder="master"/>
    <sensor name="xs" type="position" cylinder="slave"/>
    <sensor name="pm1" type="pressure" node="m1"/>
    <sensor name="pm2" type="pressure" node="m2"/>
    <controller name="stiffness" type="cascaded_stiffness" master_position="xm" slave_position="xs"
                pressure1="pm1" pressure2="pm2" valve1="v1" valve2="v2"/>
    <channel name="x" master="master" slave="slave" end_effector="slave_rod" controller="stiffness"/>
  </pneumatic_circuit>
</robot>
