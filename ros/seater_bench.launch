<!-- The seater-bench NMPC on a robot (or on seater-bench's simulator), for those who use roslaunch.
     With this folder on ROS_PACKAGE_PATH (export ROS_PACKAGE_PATH=$PWD/ros:$ROS_PACKAGE_PATH) and
     seater-bench on the PATH (or SEATER_BENCH=/path/to/.venv/bin/seater-bench):

       roslaunch ros/seater_bench.launch config:=$PWD/configs/waypoints.yaml:ros
       roslaunch ros/seater_bench.launch config:=$PWD/my-robot.yaml sim:=false odom:=/base/odom cmd_vel:=/base/cmd_vel

     config: a scenario file (goal or waypoints, obstacles, controller, the first grid case's dt and N);
     mode: realtime (a robot) or lockstep (with the simulator only); sim:=false leaves the simulator
     out, so the controller drives whatever publishes `odom` and listens on `cmd_vel`. -->
<launch>
  <arg name="config"/>
  <arg name="mode" default="realtime"/>
  <arg name="sim" default="true"/>
  <arg name="odom" default="odom"/>
  <arg name="cmd_vel" default="cmd_vel"/>

  <node name="seater_controller" pkg="seater_bench" type="controller" args="$(arg config) --mode $(arg mode)" output="screen" required="true">
    <remap from="odom" to="$(arg odom)"/>
    <remap from="cmd_vel" to="$(arg cmd_vel)"/>
  </node>
  <node if="$(arg sim)" name="seater_sim" pkg="seater_bench" type="sim" args="$(arg config) --mode $(arg mode)" output="screen">
    <remap from="odom" to="$(arg odom)"/>
    <remap from="cmd_vel" to="$(arg cmd_vel)"/>
  </node>
</launch>
