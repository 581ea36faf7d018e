<?xml version="1.0"?>
<!-- An XS 033-like 4-DOF knuckle-boom crane with a free-hanging grabber.
     Frames: base_link on the ground, z up, x forward. Meters, radians, seconds.
     Where each number comes from: models/hiab_xs033/README.md. -->
<robot name="hiab_xs033">

  <craneguard>
    <tcp link="tcp"/>
    <passive joint="grabber_swing_pitch"/>
    <passive joint="grabber_swing_roll"/>
  </craneguard>

  <link name="base_link">
    <visual><geometry><mesh filename="meshes/base.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/base.stl"/></geometry></collision>
  </link>

  <joint name="slew" type="revolute">
    <parent link="base_link"/>
    <child link="column"/>
    <origin xyz="0 0 0.50" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" velocity="0.349" effort="15000"/>
  </joint>

  <link name="column">
    <visual><geometry><mesh filename="meshes/column.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/column.stl"/></geometry></collision>
  </link>

  <!-- Positive lift raises the inner boom: the axis is -y. -->
  <joint name="lift" type="revolute">
    <parent link="column"/>
    <child link="boom"/>
    <origin xyz="0.10 0 1.10" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.2618" upper="1.3090" velocity="0.209" effort="30000"/>
  </joint>

  <link name="boom">
    <visual><geometry><mesh filename="meshes/boom.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/boom.stl"/></geometry></collision>
  </link>

  <!-- Negative fold bends the jib down relative to the inner boom. -->
  <joint name="fold" type="revolute">
    <parent link="boom"/>
    <child link="jib"/>
    <origin xyz="2.00 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.7925" upper="0.1745" velocity="0.314" effort="20000"/>
  </joint>

  <link name="jib">
    <visual><geometry><mesh filename="meshes/jib.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/jib.stl"/></geometry></collision>
  </link>

  <joint name="telescope" type="prismatic">
    <parent link="jib"/>
    <child link="extension"/>
    <origin xyz="0.40 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="1.20" velocity="0.30" effort="20000"/>
  </joint>

  <link name="extension">
    <visual><geometry><mesh filename="meshes/extension.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/extension.stl"/></geometry></collision>
  </link>

  <!-- The tool centre point G: the hanger pin, 0.15 m past the extension's end. -->
  <joint name="tcp_joint" type="fixed">
    <parent link="extension"/>
    <child link="tcp"/>
    <origin xyz="1.50 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tcp"/>

  <!-- Free hinge about the jib's horizontal cross axis. Its angle is measured relative to the
       extension, so it also absorbs the boom's pitch (lift + fold): hence the wide range. -->
  <joint name="grabber_swing_pitch" type="revolute">
    <parent link="tcp"/>
    <child link="swing_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.05" upper="3.05" velocity="10.0" effort="0"/>
    <dynamics damping="0.5"/>
  </joint>

  <link name="swing_link">
    <visual><geometry><mesh filename="meshes/swing_link.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/swing_link.stl"/></geometry></collision>
  </link>

  <!-- Second free hinge, perpendicular to the first. -->
  <joint name="grabber_swing_roll" type="revolute">
    <parent link="swing_link"/>
    <child link="rotator"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0472" upper="1.0472" velocity="10.0" effort="0"/>
    <dynamics damping="0.5"/>
  </joint>

  <link name="rotator">
    <visual><geometry><mesh filename="meshes/rotator.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/rotator.stl"/></geometry></collision>
  </link>

  <joint name="grabber_mount" type="fixed">
    <parent link="rotator"/>
    <child link="grabber"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="grabber">
    <visual><geometry><mesh filename="meshes/grabber.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/grabber.stl"/></geometry></collision>
  </link>
</robot>
