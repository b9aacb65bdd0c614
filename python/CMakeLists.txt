# SPDX-License-Identifier: BSD-3-Clause
# The `ndtkit` Python package for Debian's /usr/bin/python3: the pybind11 extension _ndtkit and
# ndtkit/__init__.py, laid out in BUILD/python/ndtkit (PYTHONPATH=BUILD/python imports it) and
# installed by scripts/install_python.sh.
# Debian's python3 (with Debian's numpy and pytest), not another one first on PATH.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 REQUIRED CONFIG)
set(NDTKIT_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "the python3 the module is for")

pybind11_add_module(ndtkit_python MODULE NO_EXTRAS src/module.cpp src/bind_cloud.cpp src/bind_map.cpp
  src/bind_registration.cpp src/bind_drive.cpp)
set_target_properties(ndtkit_python PROPERTIES OUTPUT_NAME _ndtkit
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/ndtkit)
target_link_libraries(ndtkit_python PRIVATE ndtkit_app_common ndtkit::config ndtkit::sim
  ndtkit::eval ndtkit::localization ndtkit::eandt ndtkit::map ndtkit::io fmt::fmt)
ndtkit_target_options(ndtkit_python)
# GCC 12 warns of Eigen storage "maybe uninitialized" inside pybind11's Eigen casters (a false
# positive of inlining); the library's own code keeps the warning.
target_compile_options(ndtkit_python PRIVATE -Wno-maybe-uninitialized)
configure_file(ndtkit/__init__.py ${CMAKE_CURRENT_BINARY_DIR}/ndtkit/__init__.py COPYONLY)
