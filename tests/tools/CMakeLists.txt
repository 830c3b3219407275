# Test-only tools: hostile peers and seed makers. Not installed.
add_executable(vvs-link-attack link_attack.cpp)
target_link_libraries(vvs-link-attack PRIVATE vvs_transport CLI11::CLI11 vvs_warnings)
