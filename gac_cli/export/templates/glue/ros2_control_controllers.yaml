# ros2_control_controllers.yaml: the controller_manager's and the gacx controller's parameters, with the defaults
# the controller declares (gac export --target ros2-control, gac @GAC_VERSION@, task "@TASK@" on "@ARM@").
# Load it with the controller_manager (ros2_control_node's parameters) and spawn "gacx_controller".
controller_manager:
  ros__parameters:
    update_rate: @UPDATE_RATE_HZ@  # Hz: the export's period, 1 / GLUE_PERIOD_S; the controller refuses another rate
    # true only for a hardware component whose read() blocks on the arm's packet (then also set
    # gacx_controller's hardware_blocking_read_write: true: the library is told @DELAY_CYCLES_BLOCKING@ cycle(s) instead of @DELAY_CYCLES@)
    hardware_synchronization:
      expect_blocking_read_write: false
    gacx_controller:
      type: gacx_ros2_control/GacController

gacx_controller:
  ros__parameters:
    joints: @JOINT_NAMES_YAML@  # the model file's joints, in its order
    ft_sensor:
      name: ft_sensor            # the sensor's <name>/force.x .. torque.z state interfaces
      frame:
        xyz: [0.0, 0.0, 0.0]     # m: the sensor frame's origin on the flange, in flange axes
        rpy: [0.0, 0.0, 0.0]     # rad: its orientation on the flange (URDF rpy)
      wrench_sign: 1.0           # +1: the reading is the wrench the tool side exerts on the sensor (on the robot)
      offset: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # the sensor's reading with nothing mounted on it
    tool:
      mass: -1.0                 # kg the sensor carries beyond itself: MUST be set (0 for none); -1 refuses to configure
      com: [0.0, 0.0, 0.0]       # m: its centre of mass in the sensor frame
    command_gravity: false       # true: add the library's g(q) (a hardware that does not compensate gravity itself)
    hardware_blocking_read_write: false  # as the controller_manager's expect_blocking_read_write above
    tau_limit_scale: 1.0         # the first power-on: 0.1 (the library keeps tau + g within scale * the limits)
    collision:
      force_N: 60.0              # a compensated force above it for 3 cycles starts the clean stop
      torque_Nm: 40.0            # the same for the moment about the tool point
    dry_run: false               # true: the law runs and is logged, the effort commanded is 0
    stop_after_s: 0.0            # s; 0: never (the clean stop after that time)
    log_path: ""                 # a CSV of every cycle, written at cleanup/shutdown
