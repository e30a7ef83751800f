<!-- ros2_control_plugin.xml: the pluginlib description of the gacx controller (gac export --target ros2-control,
     gac @GAC_VERSION@, task "@TASK@" on "@ARM@"; do not edit: export again). Exported by the package's CMakeLists.txt
     with pluginlib_export_plugin_description_file(controller_interface ros2_control_plugin.xml). -->
<library path="gacx_ros2_control">
  <class name="gacx_ros2_control/GacController" type="gacx_ros2_control::GacController"
         base_class_type="controller_interface::ControllerInterface">
    <description>
      gac's guided-interaction controller for the task "@TASK@" on the arm "@ARM@" (effort commands; joint positions
      and velocities and an F/T sensor as states; docs/export.md of gac).
    </description>
  </class>
</library>
