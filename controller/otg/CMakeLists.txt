# The on-line trajectory generator (paper and project modes). Real-time safe.
add_library(vvs_otg otg.cpp)
target_include_directories(vvs_otg PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vvs_otg PUBLIC Eigen3::Eigen PRIVATE vvs_warnings)

add_executable(vvs-otg-trace vvs_otg_trace_main.cpp)
target_link_libraries(vvs-otg-trace PRIVATE vvs_otg CLI11::CLI11 vvs_warnings)
