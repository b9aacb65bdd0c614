# SPDX-License-Identifier: BSD-3-Clause
# libFuzzer targets for every reader and parser (NDTKIT_BUILD_FUZZ, clang only; scripts/fuzz.sh
# builds and runs them). The library is built with coverage instrumentation and ASan + UBSan.

# ndtkit_fuzz(<name> <deps...>): fuzz_<name> from fuzz_<name>.cpp.
function(ndtkit_fuzz name)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  ndtkit_target_options(fuzz_${name})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(ndtkit_fuzz_all fuzz_${name})
endfunction()

add_custom_target(ndtkit_fuzz_all)
ndtkit_fuzz(map_file ndtkit::map)
ndtkit_fuzz(tile_index ndtkit::map)
ndtkit_fuzz(pcd ndtkit::io)
ndtkit_fuzz(ply ndtkit::io)
ndtkit_fuzz(kitti ndtkit::io)
ndtkit_fuzz(pcap ndtkit::io)
ndtkit_fuzz(ros ndtkit::io)
ndtkit_fuzz(trajectory ndtkit::io)
ndtkit_fuzz(side_files ndtkit::io)
ndtkit_fuzz(config ndtkit::config)
ndtkit_fuzz(scenario ndtkit::sim)
ndtkit_fuzz(interop ndtkit::interop)

# The seed corpus (fuzz/corpus) from ndtkit's own writers: an ordinary program.
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE ndtkit::config ndtkit::map ndtkit::io)
ndtkit_target_options(fuzz_make_seeds)
