<!-- Benchmark (bench/run_benchmarks.sh): the CPU of the whole nodelet process. A manager with one driver (the
     trajectory action server built where control_msgs is found) beside a bare manager; the benchmark node measures
     both, idle (no robot) and while it plays the robot (SERVOJ at 500 Hz, RTDE at 500 Hz, joint_states published). -->
<launch>
  <arg name="seconds" default="20"/>
  <arg name="output" default=""/>
  <arg name="rtde_port" default="30926"/>
  <node pkg="nodelet" type="nodelet" name="bare_manager" args="manager" output="log"/>
  <node pkg="nodelet" type="nodelet" name="driver_manager" args="manager" output="log"/>
  <node pkg="nodelet" type="nodelet" name="driver" args="load ur_reverse_interface/ReverseInterfaceNodelet driver_manager"
        output="log">
    <rosparam command="load" file="$(find ur_reverse_interface)/config/e_series.yaml"/>
    <param name="reverse_port" value="0"/>
    <param name="trajectory_port" value="0"/>
    <param name="script_sender_port" value="0"/>
    <param name="script_command_port" value="0"/>
    <param name="bind_address" value="127.0.0.1"/>
    <param name="robot_ip" value="127.0.0.1"/>
    <param name="rtde_port" value="$(arg rtde_port)"/>
  </node>
  <node pkg="ur_reverse_interface" type="nodelet_cpu_node" name="nodelet_cpu" output="screen" required="true">
    <param name="seconds" value="$(arg seconds)"/>
    <param name="rtde_port" value="$(arg rtde_port)"/>
    <param name="output" value="$(arg output)"/>
  </node>
</launch>
