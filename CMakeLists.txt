cmake_minimum_required(VERSION 3.25)
project(vvs_cell VERSION 0.1.0 LANGUAGES CXX)

# Two deployables: the vision server (GPU PC) and the servo controller (RT box).
# The RT box has no OpenCV/OpenGL/assimp, so the host side must be switchable off.
option(VVS_BUILD_HOST "Build the vision server (needs OpenCV, EGL/OpenGL, assimp)" ON)
option(VVS_BUILD_CONTROLLER "Build the servo controller" ON)
option(VVS_BUILD_TESTS "Build unit, integration tests and benchmarks" ON)
option(VVS_FUZZ "Build only the libFuzzer targets (needs clang)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)

# Warnings as errors for our own code; generated and third-party code opts out.
add_library(vvs_warnings INTERFACE)
target_compile_options(vvs_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                              -Wnon-virtual-dtor -Wconversion -Werror)
# GCC 12 at -O3 reports -Wrestrict inside libstdc++'s std::string (GCC bug 105329).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(vvs_warnings INTERFACE -Wno-restrict)
endif()

# Dependencies both binaries use. Host-only ones are found in host/.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Protobuf 3.21 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium>=1.0.18)

add_subdirectory(common)
add_subdirectory(proto)

if(VVS_FUZZ)
  add_subdirectory(tests/fuzz)
  return()
endif()

if(VVS_BUILD_CONTROLLER)
  add_subdirectory(controller)
endif()
if(VVS_BUILD_HOST)
  add_subdirectory(host)
endif()
add_subdirectory(hw)
include(Packaging)

if(VVS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
