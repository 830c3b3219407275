find_package(benchmark REQUIRED)
add_executable(bench_transport bench_transport.cpp)
target_include_directories(bench_transport PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_transport PRIVATE vvs_transport benchmark::benchmark vvs_warnings)
