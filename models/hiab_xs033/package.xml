<?xml version="1.0"?>
<package format="3">
  <name>hiab_xs033</name>
  <version>0.1.0</version>
  <description>An XS 033-like knuckle-boom crane model for craneguard.</description>
  <maintainer email="craneguard@example.invalid">craneguard developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
