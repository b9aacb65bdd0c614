# SPDX-License-Identifier: BSD-3-Clause
# ndtkit: NDT maps, registration and HD-map positioning.
cmake_minimum_required(VERSION 3.22)
# C is needed: PCL's VTK dependency asks for MPI's C target on Debian 12.
project(ndtkit VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(NDTKIT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(NDTKIT_BUILD_APPS "Build the ndtkit command-line program" ON)
option(NDTKIT_BUILD_BENCH "Build benchmarks (needs PCL registration)" ON)
option(NDTKIT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NDTKIT_BUILD_FUZZ "Build the libFuzzer targets in fuzz/ (clang; scripts/fuzz.sh)" OFF)
option(NDTKIT_WERROR "Treat compiler warnings as errors (scripts/test.sh turns it on)" OFF)
option(NDTKIT_BUILD_PYTHON "Build the ndtkit Python module (pybind11; needs the apps)" ON)
# No -march=native option: AVX changes Eigen's alignment of fixed-size types, so ndtkit code would
# no longer agree with Debian's PCL and Ceres, built for plain x86-64 (CHANGELOG.md).

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(NdtkitTarget)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(tsl-robin-map REQUIRED)
find_package(ZLIB REQUIRED)
find_package(zstd REQUIRED)
# Only the I/O module and the benchmarks see PCL; its headers stay out of public headers.
find_package(PCL 1.12 REQUIRED COMPONENTS common io)

add_subdirectory(src)
if(NDTKIT_BUILD_APPS)
  add_subdirectory(apps)
  if(NDTKIT_BUILD_PYTHON)
    add_subdirectory(python)
  endif()
endif()
if(NDTKIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NDTKIT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(NDTKIT_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "NDTKIT_BUILD_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  add_subdirectory(fuzz)
endif()

include(GNUInstallDirs)
install(DIRECTORY include/ndtkit DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT ndtkitTargets NAMESPACE ndtkit:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ndtkit)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/ndtkitConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/ndtkitConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ndtkit)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ndtkitConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ndtkitConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/ndtkitConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ndtkit)
