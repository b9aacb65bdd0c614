# SPDX-License-Identifier: BSD-3-Clause
# The papers' experiments (`ndtkit experiment ...`): a module of their own over the library.
add_library(ndtkit_experiments STATIC shared.cpp positioning.cpp update.cpp occupancy.cpp
  localmap.cpp)
target_include_directories(ndtkit_experiments PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ndtkit_experiments PUBLIC ndtkit_app_common
  PRIVATE ndtkit::config ndtkit::eandt ndtkit::eval ndtkit::georef ndtkit::io ndtkit::localization
  ndtkit::localmap ndtkit::map ndtkit::ndtom ndtkit::odometry ndtkit::sim ndtkit::update TBB::tbb
  spdlog::spdlog)
ndtkit_target_options(ndtkit_experiments)
