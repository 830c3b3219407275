# The RT controller. Links no OpenCV, OpenGL or assimp (checked by a test).
add_subdirectory(kinematics)
add_subdirectory(otg)

add_library(vvs_controller
  command_check.cpp
  controller_config.cpp
  drives_config.cpp
  rt/rt_loop.cpp
  servo_core.cpp
)
find_package(Threads REQUIRED)
target_link_libraries(vvs_controller PUBLIC vvs_transport vvs_kinematics vvs_otg vvs_canopen vvs_modbus Eigen3::Eigen
                                            Threads::Threads PRIVATE vvs_warnings)

add_executable(servo-controller servo_controller_main.cpp)
target_link_libraries(servo-controller PRIVATE vvs_controller CLI11::CLI11 spdlog::spdlog
                                               vvs_warnings)
