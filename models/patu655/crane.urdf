<?xml version="1.0"?>
<!-- A PATU 655-like 4-DOF forestry crane with a free-hanging log grapple.
     Frames: base_link on the ground, z up, x forward. Meters, radians, seconds.
     Where each number comes from: models/patu655/README.md. Link names follow the same roles as
     models/hiab_xs033 only so that scenarios read alike; nothing in craneguard depends on them. -->
<robot name="patu655">

  <craneguard>
    <tcp link="tcp"/>
    <passive joint="grapple_swing_pitch"/>
    <passive joint="grapple_swing_roll"/>
  </craneguard>

  <link name="base_link">
    <visual><geometry><mesh filename="meshes/base.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/base.stl"/></geometry></collision>
  </link>

  <joint name="slew" type="revolute">
    <parent link="base_link"/>
    <child link="column"/>
    <origin xyz="0 0 0.40" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" velocity="0.436" effort="25000"/>
  </joint>

  <link name="column">
    <visual><geometry><mesh filename="meshes/column.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/column.stl"/></geometry></collision>
  </link>

  <!-- Positive lift raises the lift boom: the axis is -y. -->
  <joint name="lift" type="revolute">
    <parent link="column"/>
    <child link="lift_boom"/>
    <origin xyz="0.12 0 1.426" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.3491" upper="1.3963" velocity="0.175" effort="60000"/>
  </joint>

  <link name="lift_boom">
    <visual><geometry><mesh filename="meshes/lift_boom.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/lift_boom.stl"/></geometry></collision>
  </link>

  <!-- Negative fold bends the outer boom down relative to the lift boom. -->
  <joint name="fold" type="revolute">
    <parent link="lift_boom"/>
    <child link="outer_boom"/>
    <origin xyz="2.88 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.7925" upper="0.2618" velocity="0.262" effort="40000"/>
  </joint>

  <link name="outer_boom">
    <visual><geometry><mesh filename="meshes/outer_boom.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/outer_boom.stl"/></geometry></collision>
  </link>

  <joint name="extension_slide" type="prismatic">
    <parent link="outer_boom"/>
    <child link="extension"/>
    <origin xyz="0.50 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="1.00" velocity="0.25" effort="30000"/>
  </joint>

  <link name="extension">
    <visual><geometry><mesh filename="meshes/extension.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/extension.stl"/></geometry></collision>
  </link>

  <!-- The tool centre point: the hanger pin at the extension's end. -->
  <joint name="tcp_joint" type="fixed">
    <parent link="extension"/>
    <child link="tcp"/>
    <origin xyz="2.08 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tcp"/>

  <!-- Free hinge about the boom's horizontal cross axis, measured relative to the extension
       (it absorbs the boom's pitch, lift + fold): hence the wide range. -->
  <joint name="grapple_swing_pitch" type="revolute">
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

  <joint name="grapple_swing_roll" type="revolute">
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

  <joint name="grapple_mount" type="fixed">
    <parent link="rotator"/>
    <child link="grapple"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="grapple">
    <visual><geometry><mesh filename="meshes/grapple.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/grapple.stl"/></geometry></collision>
  </link>
</robot>
