# SPDX-License-Identifier: BSD-3-Clause
find_package(GTest REQUIRED)
include(GoogleTest)

# ndtkit_test(<module>): tests/<module>/test_<module>.cpp against ndtkit::<module>.
function(ndtkit_test module)
  add_executable(test_${module} ${module}/test_${module}.cpp)
  target_link_libraries(test_${module} PRIVATE ndtkit::${module} ${ARGN} GTest::gtest_main)
  target_include_directories(test_${module} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  ndtkit_target_options(test_${module})
  # Real-data tests read ../shared/data or $NDTKIT_DATA and GTEST_SKIP with a message without it.
  target_compile_definitions(test_${module} PRIVATE
    NDTKIT_DATA_DEFAULT="${PROJECT_SOURCE_DIR}/../shared/data"
    NDTKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(test_${module} DISCOVERY_TIMEOUT 60)
endfunction()

ndtkit_test(core)
ndtkit_test(io ndtkit::map)
target_sources(test_io PRIVATE io/test_drives.cpp io/test_bags.cpp io/test_ouster.cpp)
# The Ouster test checks fields against ouster-sdk's md5 digests (OpenSSL) in its JSON files.
find_package(OpenSSL REQUIRED)
find_package(nlohmann_json REQUIRED)
target_link_libraries(test_io PRIVATE OpenSSL::Crypto nlohmann_json::nlohmann_json)
ndtkit_test(map ZLIB::ZLIB)  # zlib: the test writes a version-1 map file by hand
target_sources(test_map PRIVATE map/test_map_file_compact.cpp)
ndtkit_test(registration ndtkit::io ndtkit::sim)
ndtkit_test(config)
ndtkit_test(sim ndtkit::io)
ndtkit_test(eval)
ndtkit_test(tracking ndtkit::sim)
ndtkit_test(localization ndtkit::sim ndtkit::io)
ndtkit_test(eandt ndtkit::sim ndtkit::registration)
ndtkit_test(filters ndtkit::sim)
ndtkit_test(odometry ndtkit::io)
ndtkit_test(georef ndtkit::sim ndtkit::io ndtkit::eval)
ndtkit_test(ndtom ndtkit::sim)
ndtkit_test(localmap ndtkit::sim)
ndtkit_test(update ndtkit::io)

# The Python module with pytest (Debian's), against the command line on the same inputs.
if(TARGET ndtkit_python)
  add_test(NAME python COMMAND ${NDTKIT_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                               ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python PROPERTIES ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;NDTKIT_BIN=$<TARGET_FILE:ndtkit>;NDTKIT_SCENARIOS=${PROJECT_SOURCE_DIR}/config/scenarios")
endif()

# Exports opened by independent readers: PCL's PCD reader, yaml-cpp.
ndtkit_test(interop yaml-cpp ${PCL_LIBRARIES})
target_include_directories(test_interop SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(test_interop PRIVATE ${PCL_DEFINITIONS})
