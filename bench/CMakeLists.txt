# SPDX-License-Identifier: BSD-3-Clause
# Benchmarks compare against the real peer (PCL's NDT) in the same process.
find_package(PCL 1.12 REQUIRED COMPONENTS common io registration filters)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
add_executable(ndtkit_bench_registration bench_registration.cpp)
target_link_libraries(ndtkit_bench_registration PRIVATE CLI11::CLI11 ndtkit::registration ndtkit::io
  nlohmann_json::nlohmann_json ${PCL_LIBRARIES})
target_include_directories(ndtkit_bench_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
ndtkit_target_options(ndtkit_bench_registration)

add_executable(ndtkit_bench_sim bench_sim.cpp)
target_link_libraries(ndtkit_bench_sim PRIVATE CLI11::CLI11 ndtkit::sim nlohmann_json::nlohmann_json)
target_compile_definitions(ndtkit_bench_sim PRIVATE
  NDTKIT_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/config/scenarios")
ndtkit_target_options(ndtkit_bench_sim)

add_executable(ndtkit_bench_eandt bench_eandt.cpp)
target_link_libraries(ndtkit_bench_eandt PRIVATE CLI11::CLI11 ndtkit::eandt ndtkit::eval ndtkit::registration
  nlohmann_json::nlohmann_json)
ndtkit_target_options(ndtkit_bench_eandt)

add_executable(ndtkit_bench_weather bench_weather.cpp)
target_link_libraries(ndtkit_bench_weather PRIVATE CLI11::CLI11 ndtkit::filters ndtkit::io ndtkit::eval nlohmann_json::nlohmann_json)
ndtkit_target_options(ndtkit_bench_weather)

add_executable(ndtkit_bench_localization bench_localization.cpp)
target_link_libraries(ndtkit_bench_localization PRIVATE CLI11::CLI11 ndtkit::localization ndtkit::registration ndtkit::map ndtkit::eval
  nlohmann_json::nlohmann_json ${PCL_LIBRARIES})
target_include_directories(ndtkit_bench_localization SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
ndtkit_target_options(ndtkit_bench_localization)

add_executable(ndtkit_bench_odometry bench_odometry.cpp)
target_link_libraries(ndtkit_bench_odometry PRIVATE ndtkit::odometry ndtkit::io ndtkit::eval ndtkit::config CLI11::CLI11
  nlohmann_json::nlohmann_json ${PCL_LIBRARIES})
target_include_directories(ndtkit_bench_odometry SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
ndtkit_target_options(ndtkit_bench_odometry)
# GCC 12 flags Eigen's umeyama, instantiated by PCL's GICP, with a false -Warray-bounds.
target_compile_options(ndtkit_bench_odometry PRIVATE -Wno-array-bounds)

find_package(octomap REQUIRED)
add_executable(ndtkit_bench_occupancy bench_occupancy.cpp)
target_link_libraries(ndtkit_bench_occupancy PRIVATE ndtkit::ndtom ndtkit::sim ndtkit::io ndtkit::eval
  CLI11::CLI11 nlohmann_json::nlohmann_json ${OCTOMAP_LIBRARIES})
target_include_directories(ndtkit_bench_occupancy SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(ndtkit_bench_occupancy PRIVATE
  NDTKIT_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/config/scenarios")
ndtkit_target_options(ndtkit_bench_occupancy)

add_executable(ndtkit_bench_pipeline bench_pipeline.cpp)
target_link_libraries(ndtkit_bench_pipeline PRIVATE ndtkit::tracking ndtkit::localization ndtkit::sim ndtkit::io
  ndtkit::eval
  CLI11::CLI11 nlohmann_json::nlohmann_json ${PCL_LIBRARIES})
target_include_directories(ndtkit_bench_pipeline SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(ndtkit_bench_pipeline PRIVATE
  NDTKIT_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/config/scenarios")
ndtkit_target_options(ndtkit_bench_pipeline)

add_executable(ndtkit_bench_integrity bench_integrity.cpp)
target_link_libraries(ndtkit_bench_integrity PRIVATE ndtkit::localization ndtkit::sim ndtkit::map
  ndtkit::eval CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(ndtkit_bench_integrity PRIVATE
  NDTKIT_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/config/scenarios")
ndtkit_target_options(ndtkit_bench_integrity)

find_package(zstd REQUIRED)
add_executable(ndtkit_bench_map_file bench_map_file.cpp)
target_link_libraries(ndtkit_bench_map_file PRIVATE CLI11::CLI11 ndtkit::map ndtkit::io fmt::fmt
  nlohmann_json::nlohmann_json zstd::libzstd_shared)
ndtkit_target_options(ndtkit_bench_map_file)

add_executable(ndtkit_bench_drive_read bench_drive_read.cpp)
target_link_libraries(ndtkit_bench_drive_read PRIVATE CLI11::CLI11 ndtkit::io nlohmann_json::nlohmann_json)
ndtkit_target_options(ndtkit_bench_drive_read)
