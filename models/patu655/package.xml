<?xml version="1.0"?>
<package format="3">
  <name>patu655</name>
  <version>0.1.0</version>
  <description>A PATU 655-like forestry crane model for craneguard.</description>
  <maintainer email="craneguard@example.invalid">craneguard developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
