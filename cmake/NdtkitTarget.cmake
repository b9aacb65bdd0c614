# SPDX-License-Identifier: BSD-3-Clause
# Helpers shared by every ndtkit target: warnings, sanitizers, the ndtkit:: alias.

function(ndtkit_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
  if(NDTKIT_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(NDTKIT_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
      -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
  if(NDTKIT_BUILD_FUZZ)  # coverage for libFuzzer, and the sanitizers that turn bugs into findings
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link,address,undefined
      -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# ndtkit_module(<name> SOURCES ... DEPS ...): library ndtkit_<name>, alias ndtkit::<name>.
function(ndtkit_module name)
  cmake_parse_arguments(M "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(ndtkit_${name} ${M_SOURCES})
  add_library(ndtkit::${name} ALIAS ndtkit_${name})
  set_target_properties(ndtkit_${name} PROPERTIES EXPORT_NAME ${name} POSITION_INDEPENDENT_CODE ON)
  target_include_directories(ndtkit_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
  target_link_libraries(ndtkit_${name} PUBLIC ${M_DEPS} PRIVATE ${M_PRIVATE_DEPS})
  ndtkit_target_options(ndtkit_${name})
  install(TARGETS ndtkit_${name} EXPORT ndtkitTargets
    ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
endfunction()
