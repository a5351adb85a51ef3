cmake_minimum_required(VERSION 3.22)
project(tether_capture_msgs)

# Built by pip (scikit-build-core) into the venv that holds the ros-jazzy-* wheels:
# there is no sourced ROS install, so point ament at that prefix ourselves.
if(NOT DEFINED ENV{AMENT_PREFIX_PATH} OR "$ENV{AMENT_PREFIX_PATH}" STREQUAL "")
  if(NOT Python3_EXECUTABLE)
    if(Python_EXECUTABLE)
      set(Python3_EXECUTABLE "${Python_EXECUTABLE}")
    else()
      find_package(Python3 REQUIRED COMPONENTS Interpreter)
    endif()
  endif()
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
      "import importlib.metadata as m, pathlib; d = next(x for x in m.distributions() if any(str(p).endswith('ament_cmake_coreConfig.cmake') for p in (x.files or []))); f = next(p for p in d.files if str(p).endswith('ament_cmake_coreConfig.cmake')); print(pathlib.Path(d.locate_file(f)).resolve().parents[3])"
    OUTPUT_VARIABLE _ament_prefix OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE _ament_rc)
  if(NOT _ament_rc EQUAL 0 OR "${_ament_prefix}" STREQUAL "")
    message(FATAL_ERROR "cannot locate ament_cmake_core (the ros-jazzy-ament-cmake wheel); install the build requirements first")
  endif()
  set(ENV{AMENT_PREFIX_PATH} "${_ament_prefix}")
endif()
message(STATUS "AMENT_PREFIX_PATH: $ENV{AMENT_PREFIX_PATH}")
string(REPLACE ":" ";" _prefixes "$ENV{AMENT_PREFIX_PATH}")
list(APPEND CMAKE_PREFIX_PATH ${_prefixes})

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
# actions: their generated types use these (the ros-jazzy-action-msgs and
# ros-jazzy-unique-identifier-msgs wheels, which rclpy already pulls in)
find_package(action_msgs REQUIRED)
find_package(unique_identifier_msgs REQUIRED)

# The wheels record the include directory of the interpreter they were built with
# (.../python/cp311-cp311/include/python3.11), which does not exist here.
get_property(_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_t IN LISTS _imported)
  get_target_property(_dirs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_kept "")
    foreach(_d IN LISTS _dirs)
      if(EXISTS "${_d}" OR _d MATCHES "^\\$<")
        list(APPEND _kept "${_d}")
      endif()
    endforeach()
    set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
  endif()
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/OrbitalElements.msg"
  "msg/TetherState.msg"
  "msg/LengthCommand.msg"
  "msg/TensionCommand.msg"
  "msg/StepAck.msg"
  "msg/ReleaseEvent.msg"
  # simulation control, mirrored from ros-simulation/simulation_interfaces (docs/interfaces.md)
  "msg/Result.msg"
  "msg/SimulationState.msg"
  "msg/SimulatorFeatures.msg"
  "msg/Resource.msg"
  "msg/WorldResource.msg"
  "srv/StepSimulation.srv"
  "srv/ResetSimulation.srv"
  "srv/GetSimulationState.srv"
  "srv/SetSimulationState.srv"
  "srv/GetSimulatorFeatures.srv"
  "srv/LoadWorld.srv"
  "action/SimulateSteps.action"
  DEPENDENCIES std_msgs geometry_msgs builtin_interfaces action_msgs unique_identifier_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
