# SPDX-License-Identifier: BSD-3-Clause
# ndtkit used as a library by another project: configure against an installed ndtkit with
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=/path/to/prefix
cmake_minimum_required(VERSION 3.22)
# C is needed: PCL's VTK dependency asks for MPI's C target on Debian 12.
project(ndtkit_examples LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(ndtkit 0.1 REQUIRED)

add_executable(register_two_scans register_two_scans.cpp)
target_link_libraries(register_two_scans PRIVATE ndtkit::ndtkit)

add_executable(map_and_localize map_and_localize.cpp)
target_link_libraries(map_and_localize PRIVATE ndtkit::ndtkit)
