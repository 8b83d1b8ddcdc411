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

# The project is Python only: rclpy and the Fast DDS RMW use the C type supports. The C++
# generators (headers, C++ type supports) double the compile time, so scripts/setup.sh turns
# them off; a plain colcon build keeps them for C++ nodes (or: VAA_MSGS_CPP=1 scripts/setup.sh).
option(VAA_MSGS_CPP "generate the C++ headers and type supports too" ON)
if(NOT VAA_MSGS_CPP)
  set(_c_only_extensions "")
  foreach(_extension ${AMENT_EXTENSIONS_rosidl_generate_idl_interfaces})
    if(NOT _extension MATCHES "^rosidl_(generator|typesupport|typesupport_fastrtps|typesupport_introspection)_cpp:")
      list(APPEND _c_only_extensions "${_extension}")
    endif()
  endforeach()
  set(AMENT_EXTENSIONS_rosidl_generate_idl_interfaces ${_c_only_extensions})
  message(STATUS "vaa_msgs: C and Python only (VAA_MSGS_CPP=OFF)")
endif()

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
