cmake_minimum_required(VERSION 3.16)
project(vaa_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# One entry per message; ARCHITECTURE.md (docs/ARCHITECTURE.md) is the contract.
set(msg_files
  "msg/ActuatorCommand.msg"
  "msg/AttitudeSetpoint.msg"
  "msg/ControllerStatus.msg"
  "msg/EscStatus.msg"
  "msg/EstimatorState.msg"
  "msg/FsmCommand.msg"
  "msg/FsmState.msg"
  "msg/LinkStatus.msg"
  "msg/PhoneCommand.msg"
  "msg/RcInput.msg"
  "msg/SimStatus.msg"
  "msg/SimTruth.msg"
  "msg/TrajectorySetpoint.msg"
  "msg/VehicleCommand.msg"
  "msg/VelocityMeasurement.msg"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
