# Hardware and its stand-ins. So far: the CAN frame and the CanBus backends
# (vvs_can: socketcand client, SocketCAN, in-process SimBus, make_can_bus()
# from a URI), the socketcand protocol codec and candump's log format;
# fakecan-hub (a socketcand-protocol bus on loopback with fault injection),
# fakecan-fault (injects a fault from scripts) and vvs-candump (logs a bus).
# The CANopen / CiA 402 master, Modbus, simulated drives and cell-sim follow.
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

# What every drive backend shares: joint scaling (angle <-> counts).
add_library(vvs_drive_base drives/joint_scaling.cpp)
target_include_directories(vvs_drive_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vvs_drive_base PUBLIC vvs_common PRIVATE vvs_warnings)
