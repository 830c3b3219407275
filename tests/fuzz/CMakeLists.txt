# libFuzzer targets (preset "fuzz": clang, ASan + UBSan). Seeds live in corpus/;
# bringup/run-tests runs each for a bounded time. Regenerate the seeds with
# build/bin/vvs-fuzz-seeds tests/fuzz/corpus/datagram (default preset).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "VVS_FUZZ needs clang (libFuzzer): use the 'fuzz' preset")
endif()
add_subdirectory(${PROJECT_SOURCE_DIR}/controller ${PROJECT_BINARY_DIR}/controller)

add_executable(fuzz_datagram fuzz_datagram.cpp)
target_include_directories(fuzz_datagram PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(fuzz_datagram PRIVATE vvs_controller vvs_warnings)
target_link_options(fuzz_datagram PRIVATE -fsanitize=fuzzer)
