# Hardware and its stand-ins. So far: the CAN frame, the socketcand protocol
# codec and fakecan-hub (a socketcand-protocol bus on loopback). The CANopen /
# CiA 402 master, Modbus, simulated drives and cell-sim follow.
add_library(vvs_can can/socketcand_codec.cpp can/socketcand_bus.cpp)
target_include_directories(vvs_can PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vvs_can PRIVATE vvs_warnings)

add_executable(fakecan-hub fakecan/fakecan_hub_main.cpp)
target_link_libraries(fakecan-hub PRIVATE vvs_can vvs_common CLI11::CLI11 vvs_warnings)

# What every drive backend shares: joint scaling (angle <-> counts), the CiA 402
# profile, and the simulated CiA 402 axis the simulated drives wrap.
add_library(vvs_drive_base drives/joint_scaling.cpp drives/cia402.cpp drives/sim_axis.cpp)
target_include_directories(vvs_drive_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vvs_drive_base PUBLIC vvs_common PRIVATE vvs_warnings)

# Modbus drives: the gateway's register map, the link budget, the `modbus:`
# config and ModbusDrives (a DriveSystem, hence the controller's headers), and
# sim-modbus-drives, the simulated 7-axis gateway the tests and the demo use.
if(VVS_BUILD_CONTROLLER)
  find_package(Threads REQUIRED)
  pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET GLOBAL libmodbus>=3.1.6)
  add_library(vvs_modbus modbus/register_map.cpp modbus/link_budget.cpp
                         modbus/modbus_config.cpp modbus/modbus_drives.cpp)
  target_include_directories(vvs_modbus PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(vvs_modbus PUBLIC vvs_drive_base vvs_kinematics vvs_common
                                   PRIVATE PkgConfig::MODBUS Threads::Threads vvs_warnings)

  add_executable(sim-modbus-drives modbus/sim_modbus_drives_main.cpp)
  target_link_libraries(sim-modbus-drives PRIVATE vvs_modbus PkgConfig::MODBUS CLI11::CLI11
                                                  vvs_warnings)
endif()
