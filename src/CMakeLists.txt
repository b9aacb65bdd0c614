# SPDX-License-Identifier: BSD-3-Clause
ndtkit_module(core
  SOURCES core/point_cloud.cpp core/allocator.cpp
  DEPS Eigen3::Eigen fmt::fmt tsl::robin_map TBB::tbb)

find_package(PNG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(GEOGRAPHICLIB REQUIRED IMPORTED_TARGET geographiclib)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
find_package(nlohmann_json REQUIRED)
find_package(BZip2 REQUIRED)
# librosbag-storage's pkg-config file names a pluginlib.pc that Debian does not ship, and its
# CMake file is catkin's: the libraries by name.
set(NDTKIT_ROSBAG_LIBRARIES)
foreach(lib rosbag_storage roscpp_serialization rostime cpp_common console_bridge boost_filesystem)
  find_library(NDTKIT_LIB_${lib} ${lib} REQUIRED)
  list(APPEND NDTKIT_ROSBAG_LIBRARIES ${NDTKIT_LIB_${lib}})
endforeach()
ndtkit_module(io
  SOURCES io/atomic_file.cpp io/scan_source.cpp io/kitti.cpp io/cloud_file.cpp io/trajectory.cpp
          io/side_files.cpp io/png.cpp io/velodyne.cpp io/pcap_reader.cpp io/velodyne_pcap.cpp io/velodyne_sweeps.cpp
          io/ros_messages.cpp io/rosbag1.cpp io/rosbag2.cpp io/mcap.cpp io/bag_drive.cpp
          io/recording_writer.cpp io/rosbag1_writer.cpp
          io/scan_folder.cpp io/text_cloud.cpp io/open_drive.cpp io/kitti_writer.cpp
          io/ouster.cpp io/ouster_frames.cpp io/ouster_pcap.cpp io/lidar_capture.cpp
          io/decompress.cpp io/rosbag1_scan.cpp io/tf_tree.cpp io/geodetic.cpp
  DEPS ndtkit::core
  PRIVATE_DEPS ${PCL_LIBRARIES} PNG::PNG PkgConfig::PCAP PkgConfig::SQLITE3 PkgConfig::GEOGRAPHICLIB
               PkgConfig::LZ4 ${NDTKIT_ROSBAG_LIBRARIES} zstd::libzstd_shared ZLIB::ZLIB
               yaml-cpp TBB::tbb nlohmann_json::nlohmann_json BZip2::BZip2)
target_include_directories(ndtkit_io SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
# rosbag/bag.h includes Debian's ROS 2 pluginlib, which keeps its headers one folder down.
foreach(pkg pluginlib class_loader rcpputils rcutils ament_index_cpp)
  target_include_directories(ndtkit_io SYSTEM PRIVATE /usr/include/${pkg})
endforeach()
target_compile_definitions(ndtkit_io PRIVATE ${PCL_DEFINITIONS})

find_package(nanoflann REQUIRED)
ndtkit_module(filters
  SOURCES filters/weather.cpp
  DEPS ndtkit::core TBB::tbb)

ndtkit_module(map
  SOURCES map/cell_stats.cpp map/ndt_map.cpp map/map_file.cpp map/cell_codec.cpp
          map/cell_quantiser.cpp map/build.cpp map/tiles.cpp
  DEPS ndtkit::core ndtkit::io ndtkit::filters TBB::tbb
  PRIVATE_DEPS ZLIB::ZLIB zstd::libzstd_shared yaml-cpp)

ndtkit_module(registration
  SOURCES registration/types.cpp registration/target.cpp registration/ndt_cost.cpp
          registration/d2d_pairs.cpp registration/align.cpp registration/source.cpp
  DEPS ndtkit::core ndtkit::map TBB::tbb)
# The D2D pair loops are `#pragma omp simd` loops: -fopenmp-simd honours the pragmas without the
# OpenMP runtime (registration/d2d_pairs.hpp).
set_source_files_properties(registration/d2d_pairs.cpp PROPERTIES COMPILE_OPTIONS "-fopenmp-simd;-ffp-contract=off")

# The scan-by-scan estimators' shared stages: preprocessing, the motion model, the
# scan-to-local-map loop.
ndtkit_module(tracking
  SOURCES tracking/preprocess.cpp tracking/motion_model.cpp tracking/local_map_tracker.cpp
          tracking/map_window.cpp
  DEPS ndtkit::core ndtkit::filters ndtkit::map ndtkit::registration)

ndtkit_module(eandt
  SOURCES eandt/config.cpp eandt/voxels.cpp eandt/cluster.cpp eandt/primitives.cpp
          eandt/geometric_labeller.cpp eandt/build.cpp
  DEPS ndtkit::core ndtkit::io ndtkit::map TBB::tbb)

find_package(embree 3 REQUIRED)
ndtkit_module(sim
  SOURCES sim/world.cpp sim/raycaster.cpp sim/route.cpp sim/lidar.cpp
          sim/scenario.cpp sim/world_gen.cpp sim/gnss.cpp sim/drive.cpp
  DEPS ndtkit::core ndtkit::io TBB::tbb
  PRIVATE_DEPS embree yaml-cpp)

ndtkit_module(eval
  SOURCES eval/metrics.cpp eval/descriptivity.cpp
  DEPS ndtkit::core ndtkit::io ndtkit::registration TBB::tbb
  PRIVATE_DEPS nanoflann::nanoflann)

ndtkit_module(odometry
  SOURCES odometry/voxel_hash_map.cpp odometry/kiss_icp.cpp
  DEPS ndtkit::core ndtkit::map TBB::tbb)

find_package(Ceres REQUIRED)
ndtkit_module(georef
  SOURCES georef/gnss_ins.cpp georef/loop_closure.cpp georef/pose_graph.cpp georef/georef.cpp
  DEPS ndtkit::odometry ndtkit::registration ndtkit::eval ndtkit::io
  PRIVATE_DEPS Ceres::ceres)

ndtkit_module(ndtom
  SOURCES ndtom/occupancy_map.cpp ndtom/consistency.cpp ndtom/tracking.cpp
  DEPS ndtkit::core ndtkit::map ndtkit::registration ndtkit::tracking)

ndtkit_module(update
  SOURCES update/map_update.cpp
  DEPS ndtkit::ndtom ndtkit::map ndtkit::io TBB::tbb)

ndtkit_module(localmap
  SOURCES localmap/sliding_window.cpp localmap/keyframe_submaps.cpp localmap/local_odometry.cpp
  DEPS ndtkit::core ndtkit::map ndtkit::registration ndtkit::tracking)

ndtkit_module(localization
  SOURCES localization/localizer.cpp localization/setup.cpp localization/drive.cpp
          localization/integrity.cpp localization/register_scan.cpp
  DEPS ndtkit::registration ndtkit::filters ndtkit::tracking ndtkit::eval)

# Maps handed on to other tools and taken from them: PCD cells and points, LAS 1.4, Autoware's
# divided point-cloud map.
ndtkit_module(interop
  SOURCES interop/las.cpp interop/map_export.cpp interop/autoware.cpp
  DEPS ndtkit::core ndtkit::io ndtkit::map
  PRIVATE_DEPS ${PCL_LIBRARIES} yaml-cpp)
target_include_directories(ndtkit_interop SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(ndtkit_interop PRIVATE ${PCL_DEFINITIONS})

ndtkit_module(config
  SOURCES config/config.cpp
  DEPS ndtkit::map ndtkit::registration ndtkit::eandt ndtkit::georef ndtkit::update
       ndtkit::localmap ndtkit::localization
  PRIVATE_DEPS yaml-cpp)


# ndtkit::ndtkit: every module, for projects that use the whole toolkit (examples/).
add_library(ndtkit_all INTERFACE)
add_library(ndtkit::ndtkit ALIAS ndtkit_all)
set_target_properties(ndtkit_all PROPERTIES EXPORT_NAME ndtkit)
target_link_libraries(ndtkit_all INTERFACE ndtkit::core ndtkit::io ndtkit::filters ndtkit::map ndtkit::interop
  ndtkit::registration ndtkit::tracking ndtkit::eandt ndtkit::sim ndtkit::eval ndtkit::odometry ndtkit::georef
  ndtkit::ndtom ndtkit::update ndtkit::localmap ndtkit::localization ndtkit::config)
install(TARGETS ndtkit_all EXPORT ndtkitTargets)
