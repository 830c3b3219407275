find_package(GTest REQUIRED)

# vvs_add_gtest(<name> LABEL <module> SOURCES ... LIBS ...): one gtest binary,
# its tests discovered into ctest under the module's label.
include(GoogleTest)
function(vvs_add_gtest name)
  cmake_parse_arguments(arg "" "LABEL" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${arg_SOURCES})
  target_link_libraries(${name} PRIVATE ${arg_LIBS} GTest::gtest GTest::gtest_main vvs_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE VVS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS ${arg_LABEL} DISCOVERY_TIMEOUT 30)
endfunction()

vvs_add_gtest(test_common LABEL common
  SOURCES common/test_config_reader.cpp common/test_atomic_file.cpp common/test_rate_limiter.cpp
  LIBS vvs_common)

vvs_add_gtest(test_proto LABEL proto
  SOURCES proto/test_datagram.cpp proto/test_secure_channel.cpp proto/test_shared_key.cpp
          proto/test_endpoint.cpp proto/test_link_config.cpp
  LIBS vvs_transport)

if(VVS_BUILD_CONTROLLER)
  vvs_add_gtest(test_controller LABEL controller
    SOURCES controller/test_controller_config.cpp controller/test_command_check.cpp
            controller/otg/test_otg.cpp controller/test_command_semantics.cpp
            controller/test_servo_core.cpp controller/test_control_loop.cpp common/rt/test_rt.cpp
    LIBS vvs_controller_config vvs_controller vvs_otg)
  add_test(NAME vvs_otg_trace_cli
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/otg_trace_test.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(vvs_otg_trace_cli PROPERTIES LABELS controller)
  vvs_add_gtest(test_controller_no_alloc LABEL controller
    SOURCES controller/test_tick_no_alloc.cpp
    LIBS vvs_controller vvs_otg)
  # The RT box has no OpenCV/OpenGL/assimp: the controller must never link them.
  add_test(NAME controller_links_no_host_libraries
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/controller_links_test.sh
                   $<TARGET_FILE:servo-controller> ${CMAKE_BINARY_DIR}/CMakeCache.txt
                   ${VVS_BUILD_HOST})
  set_tests_properties(controller_links_no_host_libraries PROPERTIES LABELS controller)
  # What a command does to the arm (docs/protocol.md), checked against servo-controller
  # --dry-run in both OTG modes by a sender written from the docs alone (Python,
  # python3-protobuf, protoc).
  add_test(NAME command_semantics
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/command_semantics_test.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(command_semantics PROPERTIES LABELS controller TIMEOUT 180)
endif()

if(VVS_BUILD_HOST)
  vvs_add_gtest(test_vision LABEL vision
    SOURCES host/server/test_host_config.cpp host/server/test_cycle_average.cpp host/pbvs/test_pbvs_law.cpp
            host/pbvs/test_taught_pose.cpp host/capture/test_stereo_pairer.cpp host/server/test_servo_gate.cpp
            host/server/test_controller_link.cpp host/pbvs/test_part_velocity.cpp
    LIBS vvs_host vvs_pbvs vvs_common vvs_server)
  # The per-frame step on a recorded sequence, its commands over a loopback link.
  vvs_add_gtest(test_frame_step LABEL vision
    SOURCES host/server/test_frame_step.cpp
    LIBS vvs_server vvs_synth vvs_host vvs_transport)
  vvs_add_gtest(test_camera_sources LABEL vision
    SOURCES host/capture/test_camera_sources.cpp host/server/test_overlay.cpp
    LIBS vvs_capture vvs_synth vvs_server OpenCV::imgcodecs OpenCV::imgproc)
  vvs_add_gtest(test_camera LABEL vision
    SOURCES host/camera/test_camera.cpp host/render/test_projection.cpp
    LIBS vvs_camera OpenCV::calib3d OpenCV::imgproc)
  vvs_add_gtest(test_parts LABEL vision
    SOURCES host/parts/test_parts.cpp
    LIBS vvs_parts)
  vvs_add_gtest(test_cao_writer LABEL vision
    SOURCES host/synth/test_cao_writer.cpp
    LIBS vvs_synth vvs_parts)
endif()
# Shared-memory stereo frames (forks writer processes; no OpenCV): both builds.
vvs_add_gtest(test_shm_frames LABEL proto
  SOURCES proto/test_shm_frames.cpp
  LIBS vvs_shm_frames)

# The layer rule (docs/architecture.md, "Layers"): every include and every CMake
# link against the layer table; and the checker itself finds planted back edges.
add_test(NAME layering
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layers.py
                 ${PROJECT_SOURCE_DIR})
add_test(NAME layering_self_test
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layers.py --self-test)
set_tests_properties(layering layering_self_test PROPERTIES LABELS layering)

if(VVS_BUILD_HOST AND VVS_BUILD_CONTROLLER)
  vvs_add_gtest(test_cell LABEL hil
    SOURCES hw/sim/cell/test_cell.cpp
    LIBS vvs_cell vvs_estimate vvs_pbvs OpenCV::core)
  add_test(NAME command_lines
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_test.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(command_lines PROPERTIES LABELS bringup)
  # Both real binaries over loopback: commands flow, forged and replayed ones are refused.
  # Hardware in the loop over CANopen: fakecan-hub + sim-drives + servo-controller + vision-server.
  add_test(NAME canopen_cell
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/canopen_cell_test.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(canopen_cell PROPERTIES LABELS "bringup;drives" TIMEOUT 120)
  add_test(NAME modbus_cell
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/modbus_cell_test.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(modbus_cell PROPERTIES LABELS "bringup;drives" TIMEOUT 120)
  add_test(NAME loopback_link
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/loopback_link_test.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(loopback_link PROPERTIES LABELS "bringup;proto" TIMEOUT 120)
  # The camera pipeline: a synthetic sequence -> vision-server -> servo-controller --dry-run.
  add_test(NAME vision_pipeline
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/vision_pipeline_test.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(vision_pipeline PROPERTIES LABELS "vision;bringup" TIMEOUT 240)
  # The closed loop: fakecan-hub + cell-sim + servo-controller +
  # vision-server, checked against cell-sim's ground truth. vvs_add_hil(NAME FAULT
  # TASK [ARGS...]): hil_positioning_test.sh TASK ARGS with VVS_HIL_FAULT=FAULT
  # ("-": the task's default).
  function(vvs_add_hil name fault)
    add_test(NAME ${name}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/hil_positioning_test.sh
                     ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${ARGN})
    set_tests_properties(${name} PROPERTIES LABELS "hil" TIMEOUT 300)
    if(NOT fault STREQUAL "-")
      set_tests_properties(${name} PROPERTIES ENVIRONMENT "VVS_HIL_FAULT=${fault}")
    endif()
  endfunction()
  # A taught pose plus 3 mm, over CANopen and over Modbus.
  vvs_add_hil(hil_cell_relative_move - relative)
  vvs_add_hil(hil_cell_relative_move_modbus - relative 1 modbus)
  # The paper's trajectory generator closes the loop too: the relative move, and the
  # paper's Table I goal in both modes (target 0.1 mm / 0.05 deg).
  vvs_add_hil(hil_cell_relative_move_paper_otg - relative)
  vvs_add_hil(hil_cell_table1 - table1)
  vvs_add_hil(hil_cell_table1_paper_otg - table1)
  foreach(t hil_cell_relative_move_paper_otg hil_cell_table1_paper_otg)
    set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT "VVS_HIL_OTG=paper")
  endforeach()
  # The table1 orientation target (0.05 deg) is missed in about one trial in
  # five under the cell's lamp (docs/benchmarks.md): CI fails beyond twice it,
  # and prints the trials between.
  foreach(t hil_cell_table1 hil_cell_table1_paper_otg)
    set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT "VVS_HIL_GUARD=0.1 0.1")
  endforeach()
  # A drive fault while servoing: a controlled stop with its reason, then re-enabled.
  vvs_add_hil(hil_cell_drive_fault - fault)
  # can1 bus-off (fakecan-fault) while servoing: the same stop, reason and restart.
  vvs_add_hil(hil_cell_bus_loss bus fault)
  # vision-server killed while servoing: the controller's watchdog stops and holds.
  vvs_add_hil(hil_cell_vision_server_killed vision fault)
  # servo-controller killed while servoing: vision-server stops on the silence,
  # the drives' heartbeat consumers stop the arm; a new controller completes the move.
  vvs_add_hil(hil_cell_controller_killed controller fault)
  # cell-sim killed (the cell loses power): the controller stops on the lost bus;
  # the cell back where the arm stood and a new controller complete the move.
  vvs_add_hil(hil_cell_cell_killed cell fault)
  # The cameras dark for 1.5 s while servoing: HOLD (camera lost), then the goal.
  vvs_add_hil(hil_cell_camera_dropout - camera)
  # A bar hides the plug for 1.5 s: HOLD (ObjectM lost), then the goal.
  vvs_add_hil(hil_cell_occlusion occlusion camera)
  # The jack leaves the view and comes back (3 s): HOLD (ObjectF lost), then the goal.
  vvs_add_hil(hil_cell_jack_leaves_view leave camera)
endif()

# Bring-up: the RT-box check and CAN set-up scripts (any build), and
# the Debian packages with their units (the full build: every package).
add_test(NAME bringup_rt_check
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/rt_check_test.sh
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(bringup_rt_check PROPERTIES LABELS "bringup" TIMEOUT 120)
if(VVS_BUILD_HOST AND VVS_BUILD_CONTROLLER)
  add_test(NAME bringup_packages
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/packaging_test.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(bringup_packages PROPERTIES LABELS "bringup" TIMEOUT 600)
endif()

add_subdirectory(tools)
add_subdirectory(bench)

if(VVS_BUILD_CONTROLLER)
  vvs_add_gtest(test_kinematics LABEL kinematics
    SOURCES controller/kinematics/test_ik_roundtrip.cpp controller/kinematics/test_robot_model.cpp
            controller/kinematics/test_forward.cpp controller/kinematics/test_ik_special.cpp
    LIBS vvs_kinematics)
  vvs_add_gtest(test_kinematics_no_alloc LABEL kinematics
    SOURCES controller/kinematics/test_no_alloc.cpp
    LIBS vvs_kinematics)
  add_test(NAME vvs_kin_cli
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/kin_cli_test.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(vvs_kin_cli PROPERTIES LABELS kinematics)
endif()

# Drives: CAN backends and codecs, fakecan-hub with its faults, fakecan-fault and
# vvs-candump (spawned as processes; more with the CANopen master).
vvs_add_gtest(test_drives LABEL drives
  SOURCES hw/can/test_socketcand_codec.cpp hw/sim/fakecan/test_fakecan_hub.cpp hw/can/test_can_bus.cpp
          hw/can/test_socketcan_bus.cpp hw/can/test_open_bus.cpp hw/sim/fakecan/test_fakecan_faults.cpp
          hw/can/test_candump.cpp
  LIBS vvs_can vvs_fakecan)
target_compile_definitions(test_drives PRIVATE VVS_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(test_drives fakecan-hub fakecan-fault vvs-candump)
if(VVS_BUILD_CONTROLLER)
  vvs_add_gtest(test_canopen LABEL drives
    SOURCES hw/canopen/test_canopen.cpp hw/sim/axis/test_sim_axis.cpp hw/drives/test_joint_scaling.cpp
            hw/sim/canopen/test_sim_drive_rack.cpp
    LIBS vvs_sim_drives)
  vvs_add_gtest(test_canopen_no_alloc LABEL drives
    SOURCES hw/canopen/test_canopen_no_alloc.cpp
    LIBS vvs_sim_drives)
endif()
# The lock-free joint snapshot the simulated drive racks publish (two threads).
find_package(Threads REQUIRED)
vvs_add_gtest(test_joint_snapshot LABEL drives
  SOURCES hw/sim/axis/test_joint_snapshot.cpp
  LIBS vvs_sim_axis Threads::Threads)
# Its own binary: it replaces the global operator new to count allocations.
vvs_add_gtest(test_drives_no_alloc LABEL drives
  SOURCES hw/can/test_can_no_alloc.cpp
  LIBS vvs_can)
target_compile_definitions(test_drives_no_alloc PRIVATE
  VVS_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(test_drives_no_alloc fakecan-hub)

# Modbus drives: register map, link budget, config, and ModbusDrives against the
# real sim-modbus-drives process (TCP, and RTU over a socat pseudo-terminal pair);
# the simulated gateway and its server in-process.
if(VVS_BUILD_CONTROLLER)
  vvs_add_gtest(test_modbus LABEL drives
    SOURCES hw/modbus/test_modbus_register_map.cpp hw/modbus/test_modbus_budget.cpp
            hw/modbus/test_modbus_config.cpp hw/sim/modbus/test_sim_modbus_drives.cpp
            hw/modbus/test_modbus_drives.cpp hw/sim/modbus/test_sim_modbus_gateway.cpp
    LIBS vvs_modbus vvs_sim_modbus PkgConfig::MODBUS)
  target_compile_definitions(test_modbus PRIVATE VVS_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  add_dependencies(test_modbus sim-modbus-drives)
  # read()/write() allocate nothing (counting operator new: a binary of its own).
  vvs_add_gtest(test_modbus_no_alloc LABEL drives
    SOURCES hw/modbus/test_modbus_no_alloc.cpp
    LIBS vvs_modbus)
  target_compile_definitions(test_modbus_no_alloc PRIVATE
                             VVS_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  add_dependencies(test_modbus_no_alloc sim-modbus-drives)
  # Conformance suites written from docs/protocol.md and the Modbus / CiA 301 / 402
  # specifications (pymodbus and raw frames; a socketcand client), run against the
  # simulators; a user runs the same scripts against any gateway or drive.
  add_test(NAME conformance_modbus_gateway
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/conformance/modbus_gateway_test.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(conformance_modbus_gateway PROPERTIES LABELS drives TIMEOUT 180)
  add_test(NAME conformance_cia402_drive
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/conformance/cia402_drive_test.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(conformance_cia402_drive PROPERTIES LABELS drives TIMEOUT 180)
endif()

# Rendering context: EGL + OpenGL 4.5 core on this machine's driver (llvmpipe in CI).
if(VVS_BUILD_HOST)
  vvs_add_gtest(test_render LABEL render
    SOURCES host/render/test_gl_context.cpp
    LIBS vvs_render GTest::gmock)
  add_test(NAME vvs_gl_info_cli
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/gl_info_test.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(vvs_gl_info_cli PROPERTIES LABELS render)
  add_dependencies(test_render vvs-gl-info)
  add_test(NAME vvs_render_cli
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/render_cli_test.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(vvs_render_cli PROPERTIES LABELS render)
  vvs_add_gtest(test_part_renderer LABEL render
    SOURCES host/render/test_part_renderer.cpp host/render/test_ssd_kernel.cpp
            host/render/test_render_kernels.cpp
    LIBS vvs_part_renderer OpenCV::calib3d OpenCV::imgproc)
  # Ground truth that our renderer never drew: Blender Cycles re-renders two tiny
  # vvs-synth sequences and check_truth.py compares Blender's part masks with its
  # own projection of the CAD (tests/photoreal; skipped without blender).
  add_test(NAME photoreal_truth
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/photoreal/truth_test.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_BINARY_DIR}/photoreal-ci)
  set_tests_properties(photoreal_truth PROPERTIES LABELS "render;vision" TIMEOUT 300
                       SKIP_RETURN_CODE 77)
  # Pose estimators on synthetic stereo frames.
  vvs_add_gtest(test_estimators LABEL estimate
    SOURCES host/estimate/test_photometric_tracker.cpp host/estimate/test_paper_vvs.cpp
            host/estimate/test_paper_math.cpp host/estimate/test_track_report.cpp
    LIBS vvs_estimate vvs_synth)
endif()

# Calibration tools on synthetic board images with known ground truth.
if(VVS_BUILD_HOST)
  vvs_add_gtest(test_calib LABEL vision
    SOURCES host/calib/test_board.cpp host/calib/test_calibration.cpp
    LIBS vvs_calib vvs_common OpenCV::aruco OpenCV::calib3d OpenCV::imgcodecs)
  add_test(NAME vvs_calibrate_cli
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/calibrate_cli_test.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(vvs_calibrate_cli PROPERTIES LABELS vision TIMEOUT 120)
  add_dependencies(test_calib vvs-calibrate)
endif()
