<?xml version="1.0"?>
<package format="2">
  <name>drake_aerial</name>
  <version>0.1.0</version>
  <description>SDFormat models of the drake_aerial aerial manipulators.</description>
  <maintainer email="drake-aerial@example.invalid">drake_aerial</maintainer>
  <license>BSD-3-Clause</license>
</package>
