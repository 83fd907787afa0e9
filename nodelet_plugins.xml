<library path="lib/libur_reverse_interface_nodelet">
  <class name="ur_reverse_interface/ReverseInterfaceNodelet" type="ur_reverse_interface::ReverseInterfaceNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Streams motion commands to a Universal Robots arm over the reverse-interface protocol.
    </description>
  </class>
</library>
