# SPDX-License-Identifier: BSD-3-Clause
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(spdlog REQUIRED)

# What the program and the experiments share: configuration loading, drives by path, reports.
add_library(ndtkit_app_common STATIC common/app_common.cpp)
target_include_directories(ndtkit_app_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(ndtkit_app_common PUBLIC ndtkit::config ndtkit::io ndtkit::localization
  ndtkit::tracking nlohmann_json::nlohmann_json spdlog::spdlog)
ndtkit_target_options(ndtkit_app_common)
# The Python module (python/) links it into a shared object.
set_target_properties(ndtkit_app_common PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The papers' experiments, outside the library and the program.
add_subdirectory(${PROJECT_SOURCE_DIR}/experiments ${CMAKE_CURRENT_BINARY_DIR}/experiments)

add_executable(ndtkit ndtkit/main.cpp ndtkit/cmd_config.cpp ndtkit/cmd_map.cpp
  ndtkit/cmd_register.cpp ndtkit/cmd_demo.cpp ndtkit/cmd_sim.cpp ndtkit/cmd_eval.cpp
  ndtkit/cmd_localize.cpp ndtkit/cmd_experiment.cpp ndtkit/cmd_georef.cpp ndtkit/cmd_drive.cpp
  ndtkit/cmd_map_export.cpp ndtkit/cmd_view.cpp ndtkit/common.cpp)
target_link_libraries(ndtkit PRIVATE ndtkit_app_common ndtkit_experiments ndtkit::config
  ndtkit::registration ndtkit::map ndtkit::io ndtkit::sim ndtkit::eval ndtkit::localization
  ndtkit::eandt ndtkit::interop ndtkit::georef ndtkit::ndtom ndtkit::update ndtkit::localmap ndtkit::odometry
  TBB::tbb CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
ndtkit_target_options(ndtkit)
include(GNUInstallDirs)
target_compile_definitions(ndtkit PRIVATE
  NDTKIT_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/config/scenarios"
  NDTKIT_INSTALLED_SCENARIO_DIR="${CMAKE_INSTALL_FULL_DATADIR}/ndtkit/scenarios"
  NDTKIT_VIEWER_BUNDLE="${PROJECT_SOURCE_DIR}/viewer/dist/viewer.js"
  NDTKIT_INSTALLED_VIEWER_BUNDLE="${CMAKE_INSTALL_FULL_DATADIR}/ndtkit/viewer/viewer.js")
# The viewer's script, when scripts/install_deps.sh has built it.
install(FILES ${PROJECT_SOURCE_DIR}/viewer/dist/viewer.js DESTINATION ${CMAKE_INSTALL_DATADIR}/ndtkit/viewer
  OPTIONAL)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/scenarios DESTINATION ${CMAKE_INSTALL_DATADIR}/ndtkit)
install(TARGETS ndtkit RUNTIME DESTINATION bin)
