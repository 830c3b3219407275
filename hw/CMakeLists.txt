# Hardware and its stand-ins: the CanBus backends (vvs_can: socketcand client,
# SocketCAN, in-process SimBus, make_can_bus() from a URI), candump's log format;
# fakecan-hub (a socketcand-protocol bus on loopback with fault injection),
# fakecan-fault and vvs-candump; what the drive backends share (vvs_drive_base),
# the CANopen / CiA 402 master (vvs_canopen) and the simulated drives
# (vvs_sim_drives: SimCia402Drive and the seven-drive SimDriveRack; sim-drives).
# cell-sim follows.
add_library(vvs_can can/socketcand_codec.cpp can/socketcand_bus.cpp can/socketcan_bus.cpp
                    can/open_bus.cpp can/candump_format.cpp)
target_include_directories(vvs_can PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vvs_can PRIVATE vvs_warnings)

# fakecan-hub and its fault injection; fakecan-fault sends it one fault command.
add_library(vvs_fakecan fakecan/hub.cpp fakecan/fault_command.cpp)
target_include_directories(vvs_fakecan PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vvs_fakecan PUBLIC vvs_can vvs_common PRIVATE vvs_warnings)
add_executable(fakecan-hub fakecan/fakecan_hub_main.cpp)
target_link_libraries(fakecan-hub PRIVATE vvs_fakecan CLI11::CLI11 vvs_warnings)
add_executable(fakecan-fault fakecan/fakecan_fault_main.cpp)
target_link_libraries(fakecan-fault PRIVATE vvs_can CLI11::CLI11 vvs_warnings)

# vvs-candump: a socketcand bus logged in candump's -L format.
add_executable(vvs-candump can/vvs_candump_main.cpp)
target_link_libraries(vvs-candump PRIVATE vvs_can vvs_common CLI11::CLI11 vvs_warnings)

# What every drive backend shares: joint scaling (angle <-> counts), the CiA 402
# profile, and the simulated CiA 402 axis the simulated drives wrap.
add_library(vvs_drive_base drives/joint_scaling.cpp drives/cia402.cpp drives/sim_axis.cpp)
target_include_directories(vvs_drive_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vvs_drive_base PUBLIC vvs_common PRIVATE vvs_warnings)

# CANopen master for CiA 402 drives, and the simulated drives (controller side only:
# it needs the kinematics types of DriveSystem).
if(VVS_BUILD_CONTROLLER)
  add_library(vvs_canopen canopen/canopen.cpp canopen/sdo_client.cpp canopen/bus_load.cpp
                          canopen/canopen_config.cpp canopen/cia402_master.cpp)
  target_link_libraries(vvs_canopen PUBLIC vvs_can vvs_drive_base vvs_kinematics
                        PRIVATE vvs_warnings)
  add_library(vvs_sim_drives canopen/sim_cia402_drive.cpp canopen/sim_drive_rack.cpp)
  target_link_libraries(vvs_sim_drives PUBLIC vvs_canopen PRIVATE vvs_warnings)
endif()

if(VVS_BUILD_CONTROLLER)
  add_executable(sim-drives canopen/sim_drives_main.cpp)
  target_link_libraries(sim-drives PRIVATE vvs_sim_drives vvs_controller_config CLI11::CLI11
                                           vvs_warnings)
endif()

# Modbus drives: the gateway's register map, the link budget, the `modbus:`
# config and ModbusDrives (a DriveSystem, hence the controller's headers), and
# the simulated 7-axis gateway (vvs_sim_modbus, sim-modbus-drives) the tests
# and the demo use.
if(VVS_BUILD_CONTROLLER)
  find_package(Threads REQUIRED)
  pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET GLOBAL libmodbus>=3.1.6)
  add_library(vvs_modbus modbus/register_map.cpp modbus/link_budget.cpp
                         modbus/modbus_config.cpp modbus/modbus_drives.cpp)
  target_include_directories(vvs_modbus PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(vvs_modbus PUBLIC vvs_drive_base vvs_kinematics vvs_common
                                   PRIVATE PkgConfig::MODBUS Threads::Threads vvs_warnings)

  # The simulated gateway (registers, axes, watchdog, faults) and its libmodbus
  # server, apart from vvs_modbus so that servo-controller does not carry them;
  # sim-modbus-drives and cell-sim host it.
  add_library(vvs_sim_modbus modbus/sim_modbus_gateway.cpp)
  target_link_libraries(vvs_sim_modbus PUBLIC vvs_modbus Threads::Threads
                                       PRIVATE PkgConfig::MODBUS vvs_warnings)

  add_executable(sim-modbus-drives modbus/sim_modbus_drives_main.cpp)
  target_link_libraries(sim-modbus-drives PRIVATE vvs_sim_modbus CLI11::CLI11 vvs_warnings)
endif()

# The simulated cell (issue 9): layout, cameras rendering the arm's pose from
# the drives' actual positions into shared memory, the fault script, the
# ground-truth log. Needs both sides: the controller's kinematics and the
# host's renderer.
if(VVS_BUILD_CONTROLLER AND VVS_BUILD_HOST)
  add_library(vvs_cell cell/cell_config.cpp cell/cell_script.cpp cell/cell_cameras.cpp
                       cell/truth_log.cpp)
  target_link_libraries(vvs_cell PUBLIC vvs_kinematics vvs_synth vvs_shm_frames vvs_common
                                 PRIVATE vvs_warnings)
  add_executable(cell-sim cell/cell_sim_main.cpp)
  target_link_libraries(cell-sim PRIVATE vvs_cell vvs_sim_drives vvs_sim_modbus vvs_controller_config
                                         CLI11::CLI11 vvs_warnings)
endif()
