# SPDX-License-Identifier: BSD-3-Clause
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(spdlog REQUIRED)
add_executable(ndtkit ndtkit/main.cpp ndtkit/cmd_config.cpp ndtkit/cmd_map.cpp
  ndtkit/cmd_register.cpp ndtkit/cmd_demo.cpp ndtkit/common.cpp)
target_link_libraries(ndtkit PRIVATE ndtkit::config ndtkit::registration ndtkit::map ndtkit::io
  ndtkit::sim CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
ndtkit_target_options(ndtkit)
install(TARGETS ndtkit RUNTIME DESTINATION bin)
