# Kinematics of the 7-DOF SRS arm: robot descriptions (YAML, URDF), FK,
# Jacobian, analytic IK. The kernels are real-time safe (see each header).
find_package(urdfdom REQUIRED)

add_library(vvs_kinematics
  forward_kinematics.cpp
  robot_model.cpp
  srs_ik.cpp
  urdf_robot.cpp
)
target_link_libraries(vvs_kinematics
  PUBLIC vvs_common Eigen3::Eigen
  PRIVATE urdfdom::urdfdom_model vvs_warnings)

add_executable(vvs-kin vvs_kin_main.cpp)
target_link_libraries(vvs-kin PRIVATE vvs_kinematics CLI11::CLI11 vvs_warnings)
