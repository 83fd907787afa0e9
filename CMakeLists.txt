cmake_minimum_required(VERSION 3.16)
project(ur_reverse_interface)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

set(ROS_COMPONENTS
  roscpp roslib nodelet pluginlib dynamic_reconfigure diagnostic_updater
  std_msgs std_srvs sensor_msgs geometry_msgs trajectory_msgs tf2 tf2_ros tf2_eigen actionlib actionlib_msgs
)
# UR_SANITIZER=address builds everything with AddressSanitizer + UndefinedBehaviorSanitizer, =thread with
# ThreadSanitizer (scripts/run_sanitized_tests.sh runs the unit tests that way).
set(UR_SANITIZER "" CACHE STRING "Sanitizer build: empty, address or thread")
if(UR_SANITIZER STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(UR_SANITIZER STREQUAL "thread")
  # -Wno-tsan: GCC notes that Boost.Asio's atomic_thread_fence is not instrumented; the fences are redundant
  # with the mutexes and atomics ThreadSanitizer does see.
  add_compile_options(-fsanitize=thread -Wno-tsan)
  add_link_options(-fsanitize=thread)
elseif(NOT UR_SANITIZER STREQUAL "")
  message(FATAL_ERROR "UR_SANITIZER must be empty, address or thread, not '${UR_SANITIZER}'")
endif()
# UR_BUILD_FUZZERS builds the libFuzzer targets of test/fuzz (scripts/run_fuzzers.sh); they link the core library,
# which is then built with coverage for the fuzzer and with AddressSanitizer + UndefinedBehaviorSanitizer. Needs clang.
option(UR_BUILD_FUZZERS "Build the libFuzzer targets in test/fuzz (clang only)" OFF)
if(UR_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "UR_BUILD_FUZZERS needs clang (libFuzzer), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  if(NOT UR_SANITIZER STREQUAL "")
    message(FATAL_ERROR "UR_BUILD_FUZZERS brings its own sanitizers; leave UR_SANITIZER empty")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(catkin REQUIRED COMPONENTS ${ROS_COMPONENTS} message_generation)
find_package(Boost 1.66 REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 REQUIRED)
# The FollowJointTrajectory action is built where control_msgs is found: every ROS Noetic cell has it; Debian packages
# none, so scripts/build.sh --tests builds the test-only stand-in in test/control_msgs first.
find_package(control_msgs QUIET)
if(control_msgs_FOUND)
  message(STATUS "control_msgs found (${control_msgs_DIR}): building the follow_joint_trajectory action")
else()
  message(STATUS "control_msgs not found: the follow_joint_trajectory action is not built")
endif()

add_message_files(FILES ControlModeState.msg ReverseFrameStamped.msg TrajectoryExecutionResult.msg
                  URScriptProgramState.msg URScriptBuiltinCall.msg RobotStatus.msg)
add_service_files(FILES EnableFtRtdeInput.srv SetFrictionScales.srv SetGravity.srv SetPayload.srv SetTcpOffset.srv
                  SetToolVoltage.srv StartForceMode.srv SetSpeedSlider.srv)
add_action_files(FILES ToolContact.action)
generate_messages(DEPENDENCIES std_msgs geometry_msgs actionlib_msgs)
generate_dynamic_reconfigure_options(config/ReverseInterface.cfg)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ur_reverse_interface_core ur_reverse_interface_robot_client ur_reverse_interface_ros_mapping
            ur_reverse_interface_driver_nodelet ur_reverse_interface_urscript_sim
  CATKIN_DEPENDS ${ROS_COMPONENTS} message_runtime
)

# Our own code compiles warning-free with these: every target of this file (googletest comes prebuilt from the
# system); system headers (ROS, Boost, Eigen, gtest) are exempt.
add_compile_options(-Wall -Wextra -Wpedantic)

###########
## Core: the ROS-free layer. It must include and link nothing from ROS (test: core_is_ros_free).
###########
add_library(ur_reverse_interface_core
  src/core/logging.cpp
  src/core/driver/driver.cpp
  src/core/driver/driver_settings.cpp
  src/core/driver/driver_statistics.cpp
  src/core/driver/headless_program_sender.cpp
  src/core/driver/robot_state_link.cpp
  src/core/driver/robot_state_screen.cpp
  src/core/driver/server_generation.cpp
  src/core/driver/server_supervisor.cpp
  src/core/driver/tool_contact.cpp
  src/core/driver/tool_contact_link.cpp
  src/core/driver/trajectory_link.cpp
  src/core/driver/trajectory_runner.cpp
  src/core/execution/trajectory_execution.cpp
  src/core/execution/trajectory_monitor.cpp
  src/core/execution/trajectory_start_watch.cpp
  src/core/protocol/frame_codec.cpp
  src/core/protocol/protocol.cpp
  src/core/protocol/read_timeout.cpp
  src/core/protocol/request_line_reader.cpp
  src/core/protocol/robot_program.cpp
  src/core/protocol/rtde_protocol.cpp
  src/core/protocol/script_command_codec.cpp
  src/core/protocol/software_version.cpp
  src/core/protocol/spline_speed.cpp
  src/core/streaming/frame_chooser.cpp
  src/core/streaming/realtime_thread.cpp
  src/core/streaming/robot_step_pacing.cpp
  src/core/streaming/streaming_config.cpp
  src/core/streaming/streaming_loop.cpp
  src/core/streaming/trajectory_ledger.cpp
  src/core/transport/frames_in_flight.cpp
  src/core/transport/io_thread.cpp
  src/core/transport/reverse_interface.cpp
  src/core/transport/robot_server.cpp
  src/core/transport/rtde_client.cpp
  src/core/transport/script_command_interface.cpp
  src/core/transport/script_sender.cpp
  src/core/transport/trajectory_point_interface.cpp
)
target_include_directories(ur_reverse_interface_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>
)
# The core's private helpers (format_number.h, asio_helpers.h, ...) stay in src/core/, shared by its subfolders.
target_include_directories(ur_reverse_interface_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/core)
target_link_libraries(ur_reverse_interface_core PUBLIC Boost::headers Threads::Threads)

# The robot's end of a connection as a bare protocol probe (core demo, benchmarks, tests); ROS-free as well.
add_library(ur_reverse_interface_robot_client src/robot_client/robot_socket.cpp)
target_link_libraries(ur_reverse_interface_robot_client PUBLIC ur_reverse_interface_core)

###########
## URScript simulator: interpreter, controller and arm model (ROS-free), and its command-line tools.
###########
add_library(ur_reverse_interface_urscript_sim
  src/urscript_sim/arm.cpp
  src/urscript_sim/builtin_catalogue.cpp
  src/urscript_sim/checker.cpp
  src/urscript_sim/controller.cpp
  src/urscript_sim/interpreter.cpp
  src/urscript_sim/kinematics.cpp
  src/urscript_sim/parser.cpp
  src/urscript_sim/rtde_server.cpp
  src/urscript_sim/servo_tracking.cpp
  src/urscript_sim/value.cpp
)
target_include_directories(ur_reverse_interface_urscript_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>
)
target_include_directories(ur_reverse_interface_urscript_sim SYSTEM PRIVATE ${EIGEN3_INCLUDE_DIRS})
target_link_libraries(ur_reverse_interface_urscript_sim PUBLIC Threads::Threads)
add_executable(urscript_check src/urscript_sim/urscript_check_main.cpp)
target_link_libraries(urscript_check ur_reverse_interface_urscript_sim)
add_executable(urscript_run src/urscript_sim/urscript_run_main.cpp)
target_link_libraries(urscript_run ur_reverse_interface_urscript_sim)

###########
## ROS layers: the mapping functions and the nodelet
###########
add_library(ur_reverse_interface_ros_mapping src/ros/command_mapping.cpp src/ros/driver_diagnostics.cpp
            src/ros/robot_state_mapping.cpp)
target_include_directories(ur_reverse_interface_ros_mapping SYSTEM PUBLIC ${catkin_INCLUDE_DIRS}
                           ${EIGEN3_INCLUDE_DIRS} ${CATKIN_DEVEL_PREFIX}/include)
target_link_libraries(ur_reverse_interface_ros_mapping PUBLIC ur_reverse_interface_core ${catkin_LIBRARIES})
add_dependencies(ur_reverse_interface_ros_mapping ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})

if(control_msgs_FOUND)
  # The trajectory action's mapping functions (pure, unit-tested) and its server.
  add_library(ur_reverse_interface_trajectory_action src/ros/follow_joint_trajectory_mapping.cpp
              src/nodelet/follow_joint_trajectory_server.cpp)
  target_include_directories(ur_reverse_interface_trajectory_action SYSTEM PUBLIC ${control_msgs_INCLUDE_DIRS})
  target_link_libraries(ur_reverse_interface_trajectory_action PUBLIC ur_reverse_interface_ros_mapping
                        ${catkin_LIBRARIES})
  target_compile_definitions(ur_reverse_interface_trajectory_action PUBLIC UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS)
  add_dependencies(ur_reverse_interface_trajectory_action ${PROJECT_NAME}_generate_messages_cpp
                   ${catkin_EXPORTED_TARGETS} ${control_msgs_EXPORTED_TARGETS})
  set(TRAJECTORY_ACTION_LIBRARY ur_reverse_interface_trajectory_action)
endif()

add_library(ur_reverse_interface_driver_nodelet src/nodelet/reverse_interface_nodelet.cpp
            src/nodelet/driver_status.cpp src/nodelet/nodelet_parameters.cpp src/nodelet/realtime_command_inputs.cpp
            src/nodelet/robot_state_topics.cpp src/nodelet/script_command_services.cpp src/nodelet/trajectory_topics.cpp)
target_include_directories(ur_reverse_interface_driver_nodelet SYSTEM PUBLIC ${CATKIN_DEVEL_PREFIX}/include)
target_link_libraries(ur_reverse_interface_driver_nodelet PUBLIC ur_reverse_interface_ros_mapping
                      ${TRAJECTORY_ACTION_LIBRARY} ${catkin_LIBRARIES})
add_dependencies(ur_reverse_interface_driver_nodelet ${PROJECT_NAME}_gencfg
                 ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})

add_library(ur_reverse_interface_urscript_sim_nodelet src/urscript_sim/nodelet/urscript_sim_nodelet.cpp)
target_include_directories(ur_reverse_interface_urscript_sim_nodelet SYSTEM PUBLIC ${CATKIN_DEVEL_PREFIX}/include)
target_link_libraries(ur_reverse_interface_urscript_sim_nodelet PUBLIC ur_reverse_interface_urscript_sim
                      ur_reverse_interface_ros_mapping ur_reverse_interface_core ${catkin_LIBRARIES})
add_dependencies(ur_reverse_interface_urscript_sim_nodelet ${PROJECT_NAME}_generate_messages_cpp)

add_executable(urscript_sim_node src/urscript_sim/nodelet/urscript_sim_node.cpp)
target_include_directories(urscript_sim_node PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(urscript_sim_node SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(urscript_sim_node ${catkin_LIBRARIES})

add_executable(demo_client src/demo/demo_client.cpp)
target_include_directories(demo_client SYSTEM PRIVATE ${CATKIN_DEVEL_PREFIX}/include)
target_link_libraries(demo_client ur_reverse_interface_ros_mapping ${catkin_LIBRARIES})
add_dependencies(demo_client ${PROJECT_NAME}_generate_messages_cpp)

add_executable(reverse_interface_node src/nodelet/reverse_interface_node.cpp)
target_include_directories(reverse_interface_node PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(reverse_interface_node SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(reverse_interface_node ${catkin_LIBRARIES})

###########
## Demo: the server and a loopback robot that prints what it receives (README command 1).
###########
add_executable(core_demo src/demo/core_demo.cpp)
target_link_libraries(core_demo ur_reverse_interface_core ur_reverse_interface_robot_client)

###########
## Benchmarks (bench/run_benchmarks.sh; not part of the tests, not in the production plugin file)
###########
option(UR_BUILD_BENCHMARKS "Build the benchmarks and their nodelets (bench/run_benchmarks.sh turns this on)" OFF)
if(UR_BUILD_BENCHMARKS)
  add_executable(streaming_bench bench/streaming_bench.cpp)
  target_link_libraries(streaming_bench ur_reverse_interface_core ur_reverse_interface_robot_client)

  # The URScript simulator holding its step in real time while it runs the served program.
  add_executable(urscript_sim_bench bench/urscript_sim_bench.cpp)
  target_link_libraries(urscript_sim_bench ur_reverse_interface_core ur_reverse_interface_robot_client
                        ur_reverse_interface_urscript_sim)
  target_compile_definitions(urscript_sim_bench PRIVATE
    ROBOT_PROGRAM_PATH="${CMAKE_CURRENT_SOURCE_DIR}/urscript/external_control.urscript")

  # The age of a command when the simulated robot's control step first uses it, for the three new-input designs.
  add_executable(robot_pacing_bench bench/robot_pacing_bench.cpp)
  target_link_libraries(robot_pacing_bench ur_reverse_interface_core ur_reverse_interface_urscript_sim)
  target_compile_definitions(robot_pacing_bench PRIVATE
    ROBOT_PROGRAM_PATH="${CMAKE_CURRENT_SOURCE_DIR}/urscript/external_control.urscript")
  add_executable(command_age_bench bench/command_age_bench.cpp)
  target_link_libraries(command_age_bench ur_reverse_interface_core ur_reverse_interface_urscript_sim)
  target_compile_definitions(command_age_bench PRIVATE
    ROBOT_PROGRAM_PATH="${CMAKE_CURRENT_SOURCE_DIR}/urscript/external_control.urscript")

  # SERVOJ's hold against a bounded extrapolation behind a network that delays frames (issue 31 item 9). It steps the
  # simulator with the robot-program tests' SteppedCell, which reports through gtest: built with gtest, not a test.
  if(CATKIN_ENABLE_TESTING)
    catkin_add_executable_with_gtest(servoj_jitter_bench bench/servoj_jitter_bench.cpp)
    target_link_libraries(servoj_jitter_bench ur_reverse_interface_core ur_reverse_interface_urscript_sim)
    target_compile_definitions(servoj_jitter_bench PRIVATE
      ROBOT_PROGRAM_PATH="${CMAKE_CURRENT_SOURCE_DIR}/urscript/external_control.urscript")
  endif()

  # The attacks of issue 12 replayed while the simulated robot runs the served program and streams.
  add_executable(attack_bench bench/attack_bench.cpp)
  target_link_libraries(attack_bench ur_reverse_interface_core ur_reverse_interface_robot_client
                        ur_reverse_interface_urscript_sim)
  target_compile_definitions(attack_bench PRIVATE
    ROBOT_PROGRAM_PATH="${CMAKE_CURRENT_SOURCE_DIR}/urscript/external_control.urscript")

  # The benchmark nodelets (bench/bench_nodelet_plugins.xml): the JointState -> robot-read latency probe (also run as
  # a node of its own) and a neighbour that allocates and publishes at 1 kHz in the driver's manager.
  add_library(ur_reverse_interface_bench_nodelets bench/latency_probe.cpp bench/latency_probe_nodelet.cpp
              bench/neighbour_nodelet.cpp)
  target_include_directories(ur_reverse_interface_bench_nodelets SYSTEM PUBLIC ${catkin_INCLUDE_DIRS})
  target_link_libraries(ur_reverse_interface_bench_nodelets PUBLIC ur_reverse_interface_ros_mapping
                        ur_reverse_interface_robot_client ${catkin_LIBRARIES})
  add_executable(soak_node bench/soak_node.cpp)
  target_include_directories(soak_node SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(soak_node ur_reverse_interface_ros_mapping ${catkin_LIBRARIES})
  add_executable(robot_state_latency_node bench/robot_state_latency_node.cpp)
  target_include_directories(robot_state_latency_node SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(robot_state_latency_node ur_reverse_interface_core ur_reverse_interface_urscript_sim
                        ${catkin_LIBRARIES})
  add_executable(latency_probe_node bench/latency_probe_node.cpp)
  target_link_libraries(latency_probe_node ur_reverse_interface_bench_nodelets)
  add_executable(nodelet_cpu_node bench/nodelet_cpu_node.cpp)
  target_include_directories(nodelet_cpu_node SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(nodelet_cpu_node ur_reverse_interface_ros_mapping ur_reverse_interface_robot_client
                        ur_reverse_interface_urscript_sim ${catkin_LIBRARIES})
endif()

if(UR_BUILD_FUZZERS)
  foreach(target frame_codec trajectory_result_reader request_line_reader rtde_package_reader)
    add_executable(fuzz_${target} test/fuzz/fuzz_${target}.cpp)
    target_link_libraries(fuzz_${target} ur_reverse_interface_core)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

###########
## Tests (built by `make tests`, run by ctest)
###########
if(CATKIN_ENABLE_TESTING)
  set(CORE_TESTS
    test_action_wake_schedule
    test_confirmation_watch
    test_log_budget
    test_core_driver
    test_frame_chooser
    test_frames_in_flight
    test_headless_program_sender
    test_io_thread
    test_protocol_and_codec
    test_read_timeout
    test_reverse_interface
    test_robot_program
    test_robot_state_screen
    test_robot_step_pacing
    test_rtde_client
    test_rtde_protocol
    test_script_command_interface
    test_script_sender
    test_server_generation
    test_server_supervisor
    test_spline_speed
    test_stream_readers
    test_streaming_loop
    test_tool_contact
    test_trajectory_execution
    test_trajectory_ledger
    test_trajectory_monitor
    test_trajectory_point_interface
    test_trajectory_runner
    test_trajectory_start_watch
  )
  foreach(test_name ${CORE_TESTS})
    # test/gtest_main.cpp provides main(): the test files only define tests.
    catkin_add_gtest(${test_name} test/core/${test_name}.cpp test/gtest_main.cpp)
    target_link_libraries(${test_name} ur_reverse_interface_core ur_reverse_interface_robot_client)
    target_compile_definitions(${test_name} PRIVATE
      ROBOT_PROGRAM_PATH="${CMAKE_CURRENT_SOURCE_DIR}/urscript/external_control.urscript")
  endforeach()

  # The URScript simulator's unit tests (ROS-free).
  set(URSCRIPT_SIM_TESTS test_kinematics test_builtin_catalogue test_urscript_corpus test_urscript_interpreter
                         test_urscript_sockets test_served_program test_robot_program_review test_cell_builtins
                         test_script_commands test_rtde test_robot_state test_robot_state_link test_servo_tracking)
  foreach(test_name ${URSCRIPT_SIM_TESTS})
    catkin_add_gtest(${test_name} test/urscript_sim/${test_name}.cpp test/gtest_main.cpp)
    target_link_libraries(${test_name} ur_reverse_interface_urscript_sim ur_reverse_interface_core)
    target_compile_definitions(${test_name} PRIVATE
      ROBOT_PROGRAM_PATH="${CMAKE_CURRENT_SOURCE_DIR}/urscript/external_control.urscript"
      URSCRIPT_CORPUS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/test/urscript_sim/corpus")
  endforeach()

  foreach(test_name test_command_mapping test_driver_diagnostics test_robot_state_mapping test_spsc_ring)
    catkin_add_gtest(${test_name} test/ros/${test_name}.cpp test/gtest_main.cpp)
    target_link_libraries(${test_name} ur_reverse_interface_ros_mapping)
  endforeach()

  if(control_msgs_FOUND)
    catkin_add_gtest(test_follow_joint_trajectory_mapping test/ros/test_follow_joint_trajectory_mapping.cpp
                     test/gtest_main.cpp)
    target_link_libraries(test_follow_joint_trajectory_mapping ur_reverse_interface_trajectory_action)
  endif()

  find_package(rostest REQUIRED)
  # One checker binary per suite, each run whole by its .test file: no test filter for a renamed test to fall out of.
  foreach(suite driver_inputs driver_lifecycle driver_faults manager_stall)
    add_rostest_gtest(test_${suite} test/rostest/${suite}.test test/rostest/test_${suite}.cpp)
    target_include_directories(test_${suite} SYSTEM PRIVATE ${CATKIN_DEVEL_PREFIX}/include)
    target_link_libraries(test_${suite} ur_reverse_interface_ros_mapping ur_reverse_interface_robot_client
                          ${catkin_LIBRARIES})
    add_dependencies(test_${suite} ${PROJECT_NAME}_generate_messages_cpp)
  endforeach()
  add_rostest(test/rostest/node_inputs.test DEPENDENCIES test_driver_inputs)
  # The simulated controller running the served program: the frames it reads, headless mode, two drivers.
  foreach(suite simulator_frames headless two_drivers script_commands_ros robot_state_ros)
    string(REGEX REPLACE "_ros$" "" test_file ${suite})
    add_rostest_gtest(test_${suite} test/rostest/${test_file}.test test/rostest/test_${suite}.cpp)
    target_include_directories(test_${suite} SYSTEM PRIVATE ${CATKIN_DEVEL_PREFIX}/include)
    target_link_libraries(test_${suite} ur_reverse_interface_ros_mapping ur_reverse_interface_robot_client
                          ${catkin_LIBRARIES})
    add_dependencies(test_${suite} ${PROJECT_NAME}_generate_messages_cpp urscript_sim_node
                     ur_reverse_interface_urscript_sim_nodelet)
  endforeach()

  if(control_msgs_FOUND)
    add_rostest_gtest(test_trajectory_action_ros test/rostest/trajectory_action.test
                      test/rostest/test_trajectory_action_ros.cpp)
    target_include_directories(test_trajectory_action_ros SYSTEM PRIVATE ${CATKIN_DEVEL_PREFIX}/include
                               ${control_msgs_INCLUDE_DIRS})
    target_link_libraries(test_trajectory_action_ros ur_reverse_interface_ros_mapping ${catkin_LIBRARIES})
    add_dependencies(test_trajectory_action_ros ${PROJECT_NAME}_generate_messages_cpp urscript_sim_node
                     ur_reverse_interface_urscript_sim_nodelet ur_reverse_interface_driver_nodelet)
    # A robot that never answers, its RTDE state scripted in the checker (the simulator's RTDE interface).
    add_rostest_gtest(test_silent_robot_ros test/rostest/silent_robot.test test/rostest/test_silent_robot_ros.cpp)
    target_include_directories(test_silent_robot_ros SYSTEM PRIVATE ${CATKIN_DEVEL_PREFIX}/include
                               ${control_msgs_INCLUDE_DIRS})
    target_link_libraries(test_silent_robot_ros ur_reverse_interface_ros_mapping ur_reverse_interface_robot_client
                          ur_reverse_interface_urscript_sim ${catkin_LIBRARIES})
    add_dependencies(test_silent_robot_ros ${PROJECT_NAME}_generate_messages_cpp ur_reverse_interface_driver_nodelet)
  endif()

  add_test(NAME urscript_command_line_tools
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test/urscript_sim/check_cli.sh $<TARGET_FILE:urscript_check>
            $<TARGET_FILE:urscript_run> ${CMAKE_CURRENT_SOURCE_DIR}/test/urscript_sim/corpus
  )

  add_test(NAME core_is_ros_free
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test/check_core_is_ros_free.sh
            $<TARGET_FILE:ur_reverse_interface_core>
            ${CMAKE_CURRENT_SOURCE_DIR}/src/core
            ${CMAKE_CURRENT_SOURCE_DIR}/include/ur_reverse_interface/core
  )
endif()

###########
## Install
###########
install(TARGETS ur_reverse_interface_core ur_reverse_interface_robot_client ur_reverse_interface_ros_mapping
                ur_reverse_interface_driver_nodelet ur_reverse_interface_urscript_sim_nodelet
                ur_reverse_interface_urscript_sim ${TRAJECTORY_ACTION_LIBRARY}
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION}
)
install(TARGETS core_demo demo_client urscript_sim_node reverse_interface_node urscript_check urscript_run
        RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
# package.xml exports it, so it goes along even without the benchmarks (a class whose library is missing only fails
# when somebody loads it).
install(FILES bench/bench_nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/bench)
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY urscript DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
