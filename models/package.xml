<?xml version="1.0"?>
<package format="2">
  <name>drake_hand</name>
  <version>0.1.0</version>
  <description>Models of the drake-hand project: the 7-link rigid-soft tendon-driven finger.</description>
  <maintainer email="drake-hand@example.invalid">drake-hand developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
