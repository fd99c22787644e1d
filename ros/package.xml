<?xml version="1.0"?>
<!-- Lets roslaunch find seater-bench's two nodes: put this folder on ROS_PACKAGE_PATH
     (export ROS_PACKAGE_PATH=$PWD/ros:$ROS_PACKAGE_PATH); see docs/ros.md. -->
<package format="2">
  <name>seater_bench</name>
  <version>0.1.0</version>
  <description>The seater-bench NMPC controller and simulator as ROS 1 nodes.</description>
  <maintainer email="seater-bench@localhost">seater-bench</maintainer>
  <license>MIT</license>
  <buildtool_depend>catkin</buildtool_depend>
</package>
