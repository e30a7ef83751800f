<?xml version="1.0"?>
<!-- ros2_control_package.xml: the package.xml of the package holding the gacx controller plugin (gac export
     --target ros2-control, gac @GAC_VERSION@, task "@TASK@" on "@ARM@"); copy it as package.xml. -->
<package format="3">
  <name>gacx_ros2_control</name>
  <version>0.0.0</version>
  <description>gac's controller for the task "@TASK@" on "@ARM@" as a ros2_control controller plugin.</description>
  <maintainer email="you@example.com">set the maintainer</maintainer>
  <license>set the licence</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <depend>controller_interface</depend>
  <depend>hardware_interface</depend>
  <depend>pluginlib</depend>
  <depend>rclcpp</depend>
  <depend>rclcpp_lifecycle</depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
