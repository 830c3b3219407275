# Test-only tools: hostile peers and seed makers. Not installed.
add_executable(vvs-link-attack link_attack.cpp)
target_link_libraries(vvs-link-attack PRIVATE vvs_transport CLI11::CLI11 vvs_warnings)

add_executable(vvs-fuzz-seeds make_fuzz_seeds.cpp)
target_include_directories(vvs-fuzz-seeds PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(vvs-fuzz-seeds PRIVATE vvs_transport vvs_warnings)
