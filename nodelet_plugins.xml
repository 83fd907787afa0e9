<class_libraries>
<library path="lib/libur_reverse_interface_nodelet">
  <class name="ur_reverse_interface/ReverseInterfaceNodelet" type="ur_reverse_interface::ReverseInterfaceNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Streams motion commands to a Universal Robots arm over the reverse-interface protocol.
    </description>
  </class>
</library>
<library path="lib/libur_reverse_interface_fake_robot_nodelet">
  <class name="ur_reverse_interface/FakeRobotNodelet" type="ur_reverse_interface::FakeRobotNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      A fake robot that connects to the driver like the robot program does; publishes what it receives.
    </description>
  </class>
</library>
<library path="lib/libur_reverse_interface_latency_probe">
  <class name="ur_reverse_interface/LatencyProbeNodelet" type="ur_reverse_interface::bench::LatencyProbeNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Benchmark only (bench/run_benchmarks.sh): publishes joint commands to a driver in the same manager and times
      them to the frame the robot reads.
    </description>
  </class>
</library>
</class_libraries>
